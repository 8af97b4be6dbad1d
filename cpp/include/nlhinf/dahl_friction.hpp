// Viscous + Dahl friction acting independently in each joint (paper (23)–(26)).
//
//   F   = fv q̇ + Fd                                  (23),(25)
//   Ḟd = σ1 q̇ − σ1 diag|q̇| FC⁻¹ Fd + w2             (24),(26)
#pragma once

#include "nlhinf/types.hpp"

namespace nlhinf {

template <int N>
struct DahlFriction {
  Vec<N> fv = Vec<N>::Ones();      // viscous coefficients, ≥ 0
  Vec<N> sigma1 = Vec<N>::Ones();  // Dahl stiffness, > 0
  Vec<N> fc = Vec<N>::Ones();      // Coulomb levels F_C, > 0

  // Total friction torque F (23), N×1.
  Vec<N> torque(const Vec<N>& v, const Vec<N>& Fd) const {
    return fv.cwiseProduct(v) + Fd;
  }

  // Dahl state rate Ḟd (26), N×1.
  Vec<N> rate(const Vec<N>& v, const Vec<N>& Fd, const Vec<N>& w2) const {
    return sigma1.cwiseProduct(v - v.cwiseAbs().cwiseProduct(Fd).cwiseQuotient(fc)) + w2;
  }
};

// The paper's friction: fv = diag(1, 1.2), σ1 = diag(1, 1), FC = diag(5, 1).
inline DahlFriction<2> paper_friction() {
  DahlFriction<2> f;
  f.fv << 1.0, 1.2;
  f.sigma1 << 1.0, 1.0;
  f.fc << 5.0, 1.0;
  return f;
}

}  // namespace nlhinf
