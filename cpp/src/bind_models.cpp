// Arms, friction models and plants, constructed by keyword (parameters cross by name).
#include <algorithm>

#include "bound_types.hpp"

namespace nlhinf_py {

using namespace nlhinf;

namespace {

template <class F>
F friction_as(const DahlN& f) {
  return F(f.fv(), f.sigma1(), f.fc());
}
template <class F>
F friction_as(const LuGreN& f) {
  return F(f.sigma0(), f.sigma1(), f.sigma2(), f.fc(), f.fs(), f.vs());
}

// The joint count of a friction model given per joint: every argument must have the same
// length. If they do not, the message names the argument whose length differs from most of the
// others (the first one on a tie) and lists every length.
int joint_count(std::initializer_list<std::pair<py::handle, const char*>> args) {
  std::vector<py::ssize_t> lengths;
  for (const auto& [h, name] : args) lengths.push_back(real_array(h, name, -1, -1).shape(0));
  auto votes = [&](py::ssize_t len) { return std::count(lengths.begin(), lengths.end(), len); };
  py::ssize_t common = lengths[0];
  for (py::ssize_t len : lengths)
    if (votes(len) > votes(common)) common = len;
  std::size_t odd = 0;
  while (odd < lengths.size() && lengths[odd] == common) ++odd;
  if (odd == lengths.size()) {
    if (common < 1) raise_parameter_error(args.begin()->second, "[]", "needs one entry per joint (at least one)");
    return static_cast<int>(common);
  }
  std::string all;
  std::size_t i = 0;
  for (const auto& [h, name] : args) {
    if (i > 0) all += ", ";
    all += std::string(name) + " " + std::to_string(lengths[i]);
    ++i;
  }
  raise_parameter_error((args.begin() + odd)->second, "<" + std::to_string(lengths[odd]) + " entries>",
                        "every parameter needs one entry per joint, the same number (got " + all + ")");
}

template <class F>
py::dict blocks_dict(const LinearBlocks<F::dof>& b) {
  py::dict d;
  d["rate_v"] = to_numpy(b.rate_v);
  d["rate_s"] = to_numpy(b.rate_s);
  d["torque_v"] = to_numpy(b.torque_v);
  d["torque_s"] = to_numpy(b.torque_s);
  d["torque_w2"] = to_numpy(b.torque_w2);
  d["rate_w2"] = to_numpy(b.rate_w2);
  return d;
}

// Methods every friction model offers to Python.
template <class F, class Cls>
void friction_methods(Cls& cls) {
  cls.def_property_readonly("dof", &F::nv)
      .def("evaluate", [](const F& f, py::handle v, py::handle s, py::handle w2) {
             const int n = f.nv();
             Eigen::VectorXd s_dot(n), F_(n);
             f.evaluate(vec_arg<Dynamic>(v, "v", n), vec_arg<Dynamic>(s, "s", n), vec_arg<Dynamic>(w2, "w2", n), s_dot, F_);
             return py::make_tuple(to_numpy(s_dot), to_numpy(F_));
           }, py::arg("v"), py::arg("s"), py::arg("w2"), "(s_dot, F): the friction state's rate and the friction torque.")
      .def("linear_blocks", [](const F& f, py::handle v_bar) {
             return blocks_dict<F>(f.linear_blocks(vec_arg<Dynamic>(v_bar, "v_bar", f.nv())));
           }, py::arg("v_bar"), "Diagonals of the linearization at rest with the describing-function leak at v_bar.")
      .def("stored_energy", [](const F& f, py::handle s) { return f.stored_energy(vec_arg<Dynamic>(s, "s", f.nv())); },
           py::arg("s"));
}

// Methods every plant offers to Python.
template <class P, class Cls>
void plant_methods(Cls& cls) {
  using State = typename P::State;
  constexpr int n = P::dof, nx = P::nx, nw = P::nw;
  cls.def_property_readonly("dof", &P::nv)
      .def_property_readonly("torque_limit", [](const P& p) { return to_numpy(p.torque_limit()); })
      .def("rhs", [](const P& p, py::handle q_d, py::handle x, py::handle tau, py::handle w) {
             auto d = p.createData();
             State dx;
             p.rhs(d, vec_arg<n>(q_d, "q_d"), vec_arg<nx>(x, "x"), vec_arg<n>(tau, "tau"), vec_arg<nw>(w, "w"), dx);
             return to_numpy(dx);
           }, py::arg("q_d"), py::arg("x"), py::arg("tau"), py::arg("w"),
           "State rate of x = (e, v, s) for the absolute torque tau and w = (w0, w1, w2).")
      .def("step", [](const P& p, py::handle q_d, py::handle x, py::handle tau, py::handle w, py::handle dt) {
             auto d = p.createData();
             State s = vec_arg<nx>(x, "x");
             const auto qd = vec_arg<n>(q_d, "q_d");
             const auto t = vec_arg<n>(tau, "tau");
             const auto wv = vec_arg<nw>(w, "w");
             p.step(d, qd, s, t, wv, check::positive(real_arg(dt, "dt"), "dt"));
             return to_numpy(s);
           }, py::arg("q_d"), py::arg("x"), py::arg("tau"), py::arg("w"), py::arg("dt"),
           "x after one plant step of dt (RK4; split exponential step for stiff friction).")
      .def("stored_energy", [](const P& p, py::handle q_d, py::handle x) {
             auto d = p.createData();
             return p.stored_energy(d, vec_arg<n>(q_d, "q_d"), vec_arg<nx>(x, "x"));
           }, py::arg("q_d"), py::arg("x"));
}

template <class P, class FN>
void bind_plant(py::module_& m, const char* name, const char* doc) {
  py::class_<P> cls(m, name, doc);
  cls.def(py::init([](py::handle arm_arg, py::handle friction_arg, py::object torque_limit) {
            const TwoLinkArm& arm = object_arg<TwoLinkArm>(arm_arg, "arm");
            const FN& friction = object_arg<FN>(friction_arg, "friction");
            if (friction.nv() != arm.nv())  // before friction_as reads the arm's joint count of entries
              raise_parameter_error("friction", "<" + std::to_string(friction.nv()) + " joints>",
                                    "must have as many joints as the arm (" + std::to_string(arm.nv()) + ")");
            return P(arm, friction_as<typename P::Friction>(friction), limit_arg<2>(torque_limit, "torque_limit", 2));
          }), py::arg("arm"), py::arg("friction"), py::arg("torque_limit") = py::none());
  cls.def_property_readonly("arm", &P::arm);
  plant_methods<P>(cls);
}

}  // namespace

void bind_models(py::module_& m) {
  py::class_<TwoLinkArm>(m, "TwoLinkArm", "The paper's 2-DOF arm (formulation §1).")
      .def(py::init([](py::handle m11, py::handle m12, py::handle m22, py::handle b, py::handle g1, py::handle g2) {
             return TwoLinkArm(real_arg(m11, "m11"), real_arg(m12, "m12"), real_arg(m22, "m22"), real_arg(b, "b"),
                               real_arg(g1, "g1"), real_arg(g2, "g2"));
           }), py::kw_only(), py::arg("m11"), py::arg("m12"), py::arg("m22"), py::arg("b"), py::arg("g1"), py::arg("g2"))
      .def_property_readonly("dof", &TwoLinkArm::nv)
      .def_property_readonly("m11", &TwoLinkArm::m11)
      .def_property_readonly("m12", &TwoLinkArm::m12)
      .def_property_readonly("m22", &TwoLinkArm::m22)
      .def_property_readonly("b", &TwoLinkArm::b)
      .def_property_readonly("g1", &TwoLinkArm::g1)
      .def_property_readonly("g2", &TwoLinkArm::g2)
      .def("mass", [](const TwoLinkArm& a, py::handle q) { auto d = a.createData(); return to_numpy(a.mass(d, vec_arg<2>(q, "q"))); }, py::arg("q"))
      .def("coriolis", [](const TwoLinkArm& a, py::handle q, py::handle v) {
             auto d = a.createData();
             return to_numpy(a.coriolis(d, vec_arg<2>(q, "q"), vec_arg<2>(v, "v")));
           }, py::arg("q"), py::arg("v"))
      .def("gravity", [](const TwoLinkArm& a, py::handle q) { auto d = a.createData(); return to_numpy(a.gravity(d, vec_arg<2>(q, "q"))); }, py::arg("q"))
      .def("bias", [](const TwoLinkArm& a, py::handle q, py::handle v) {
             auto d = a.createData();
             return to_numpy(a.bias(d, vec_arg<2>(q, "q"), vec_arg<2>(v, "v")));
           }, py::arg("q"), py::arg("v"), "C(q, v) v + G(q).")
      .def("gravity_jacobian", [](const TwoLinkArm& a, py::handle q) {
             auto d = a.createData();
             return to_numpy(a.gravity_jacobian(d, vec_arg<2>(q, "q")));
           }, py::arg("q"))
      .def("potential_energy", [](const TwoLinkArm& a, py::handle q) { auto d = a.createData(); return a.potential_energy(d, vec_arg<2>(q, "q")); },
           py::arg("q"));

  py::class_<DahlN> dahl(m, "DahlFriction", "Viscous + Dahl friction per joint (paper (23)-(26)).");
  dahl.def(py::init([](py::handle fv, py::handle sigma1, py::handle fc) {
             const int n = joint_count({{fv, "fv"}, {sigma1, "sigma1"}, {fc, "fc"}});
             return DahlN(vec_arg<Dynamic>(fv, "fv", n), vec_arg<Dynamic>(sigma1, "sigma1", n), vec_arg<Dynamic>(fc, "fc", n));
           }), py::kw_only(), py::arg("fv"), py::arg("sigma1"), py::arg("fc"))
      .def_property_readonly("fv", [](const DahlN& f) { return to_numpy(f.fv()); })
      .def_property_readonly("sigma1", [](const DahlN& f) { return to_numpy(f.sigma1()); })
      .def_property_readonly("fc", [](const DahlN& f) { return to_numpy(f.fc()); });
  friction_methods<DahlN>(dahl);

  py::class_<LuGreN> lugre(m, "LuGreFriction", "LuGre friction per joint (Canudas de Wit et al. 1995).");
  lugre.def(py::init([](py::handle sigma0, py::handle sigma1, py::handle sigma2, py::handle fc, py::handle fs, py::handle vs) {
              const int n = joint_count({{sigma0, "sigma0"}, {sigma1, "sigma1"}, {sigma2, "sigma2"}, {fc, "fc"},
                                         {fs, "fs"}, {vs, "vs"}});
              return LuGreN(vec_arg<Dynamic>(sigma0, "sigma0", n), vec_arg<Dynamic>(sigma1, "sigma1", n),
                            vec_arg<Dynamic>(sigma2, "sigma2", n), vec_arg<Dynamic>(fc, "fc", n), vec_arg<Dynamic>(fs, "fs", n),
                            vec_arg<Dynamic>(vs, "vs", n));
            }), py::kw_only(), py::arg("sigma0"), py::arg("sigma1"), py::arg("sigma2"), py::arg("fc"), py::arg("fs"), py::arg("vs"))
      .def_property_readonly("sigma0", [](const LuGreN& f) { return to_numpy(f.sigma0()); })
      .def_property_readonly("sigma1", [](const LuGreN& f) { return to_numpy(f.sigma1()); })
      .def_property_readonly("sigma2", [](const LuGreN& f) { return to_numpy(f.sigma2()); })
      .def_property_readonly("fc", [](const LuGreN& f) { return to_numpy(f.fc()); })
      .def_property_readonly("fs", [](const LuGreN& f) { return to_numpy(f.fs()); })
      .def_property_readonly("vs", [](const LuGreN& f) { return to_numpy(f.vs()); })
      .def("advance", [](const LuGreN& f, py::handle v0, py::handle v1, py::handle w2, py::handle h, py::handle z) {
             const int n = f.nv();
             Eigen::VectorXd zz = vec_arg<Dynamic>(z, "z", n);
             f.advance(vec_arg<Dynamic>(v0, "v0", n), vec_arg<Dynamic>(v1, "v1", n), vec_arg<Dynamic>(w2, "w2", n),
                       check::positive(real_arg(h, "h"), "h"), zz);
             return to_numpy(zz);
           }, py::arg("v0"), py::arg("v1"), py::arg("w2"), py::arg("h"), py::arg("z"),
           "z after time h of a step whose velocity goes from v0 to v1 (exponential update at the mid-point velocity).");
  friction_methods<LuGreN>(lugre);

  bind_plant<TwoLinkDahl, DahlN>(m, "TwoLinkDahlPlant", "The 2-DOF arm with viscous + Dahl friction (plant.hpp).");
  bind_plant<TwoLinkLuGre, LuGreN>(m, "TwoLinkLuGrePlant", "The 2-DOF arm with LuGre friction (plant.hpp).");
}

}  // namespace nlhinf_py
