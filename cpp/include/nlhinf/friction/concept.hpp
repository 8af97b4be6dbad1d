// The friction concept: what Plant, the controllers and the bindings use of a friction model.
// Elementwise per joint (no Data); every model is a class template on the joint count N.
//
//   static constexpr int dof = N;          joints (Dynamic: run time)
//   static constexpr const char* name;     the model's name in class names ("Dahl": DahlFriction,
//                                          TwoLinkDahlPlant, UrdfDahlHinfRegulator, ...)
//   static constexpr const char* summary;  one line for the Python class's docstring
//   static constexpr bool has_state;       false for a stateless (static) model: its n state slots
//                                          keep ṡ = 0 and are never read, so the plant's layout
//                                          x = (e, v, s), w = (w0, w1, w2) stays the same for every
//                                          model; designs that need a friction state (the H∞
//                                          problem, the friction observer) refuse such a model
//   static constexpr const char* state_name;  label of the state ("F" for Dahl's Fd, "z" for LuGre)
//   static constexpr bool stiff;           true: the plant advances the state of a fast-sliding
//                                          joint by advance_at() (exact exponential update), with
//                                          decay_at() and damping() = ∂F/∂ṡ (friction/lugre.hpp)
//   static constexpr bool w2_enters_torque;   false when ∂F/∂w2 = 0; when true, w2_torque() gives
//                                          ∂F/∂w2 and w2_rate() ∂ṡ/∂w2
//   static constexpr std::array<const char*, K> parameters;   constructor arguments, in order, each
//                                          a JointVec (the bindings name them after this list)
//   auto values() const;                   std::tie of those K vectors, in the same order
//   int nv() const;
//   void evaluate(v, s, w2, s_dot, F) const;   ṡ and the total friction torque F
//   LinearBlocks<dof> linear_blocks(v_bar) const;   the linearization at rest with the
//                                          describing-function leak Λ at joint speed v̄ (formulation §5)
//   double advance_held(i, v, b, h, s) const;   joint i's state after h of ṡ = rate(v, s) + (w2 = b)
//                                          with v and b held: the friction observer's update
//                                          (control/friction_observer.hpp); stable for any stiffness
//   double stored_energy(s) const;         the storage of the friction state (energy checks)
//
// The disturbance w2 has the units of a friction force rate [N m/s] for every model: it is the
// paper's w2 for Dahl, and a model whose state is not a force scales it (LuGre: ż gets w2/σ0).
#pragma once

#include <tuple>
#include <utility>

#include "nlhinf/types.hpp"

namespace nlhinf {

// Diagonal blocks of a friction model linearized at v = 0, s = 0 with the describing-function
// leak at v̄ (formulation §5): ṡ ≈ rate_v v + rate_s s + rate_w2 w2, F ≈ torque_v v + torque_s s
// + torque_w2 w2. rate_s = −Λ.
template <int N>
struct LinearBlocks {
  Vec<N> rate_v, rate_s, torque_v, torque_s, torque_w2, rate_w2;
};

// The same model for another joint count (e.g. a run-time sized model for a 2-DOF plant), from
// its parameters: To's constructor checks them again.
template <class To, class From>
To friction_as(const From& f) {
  return std::apply([](const auto&... values) { return To(values...); }, f.values());
}

}  // namespace nlhinf
