// The 2-DOF arm and every friction model of the core (friction/models.hpp), constructed by keyword
// (parameters cross by name). Their plants and controllers: bind_family.hpp.
#include <algorithm>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "bound_types.hpp"

namespace nlhinf_py {

using namespace nlhinf;

namespace {

// The joint count of a friction model given per joint: every argument must have the same
// length. If they do not, the message names the argument whose length differs from most of the
// others (the first one on a tie) and lists every length.
int joint_count(const std::vector<std::pair<py::handle, const char*>>& args) {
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
      .def(
          "evaluate",
          [](const F& f, py::handle v, py::handle s, py::handle w2) {
            const int n = f.nv();
            Eigen::VectorXd s_dot(n), F_(n);
            f.evaluate(vec_arg<Dynamic>(v, "v", n), vec_arg<Dynamic>(s, "s", n), vec_arg<Dynamic>(w2, "w2", n), s_dot,
                       F_);
            return py::make_tuple(to_numpy(s_dot), to_numpy(F_));
          },
          py::arg("v"), py::arg("s"), py::arg("w2"), "(s_dot, F): the friction state's rate and the friction torque.")
      .def(
          "linear_blocks",
          [](const F& f, py::handle v_bar) {
            return blocks_dict<F>(f.linear_blocks(vec_arg<Dynamic>(v_bar, "v_bar", f.nv())));
          },
          py::arg("v_bar"), "Diagonals of the linearization at rest with the describing-function leak at v_bar.")
      .def(
          "stored_energy", [](const F& f, py::handle s) { return f.stored_energy(vec_arg<Dynamic>(s, "s", f.nv())); },
          py::arg("s"));
}

// The Python class of friction model F (run-time sized): constructed by keyword, one argument per
// entry of F::parameters (each a vector of one entry per joint), which it also offers as properties.
template <std::size_t>
using Handle = py::handle;

template <class F, std::size_t... I>
void bind_friction(py::module_& m, const char* doc, std::index_sequence<I...>) {
  py::class_<F> cls(m, (std::string(F::name) + "Friction").c_str(), doc);
  cls.def(py::init([](Handle<I>... args) {
            const std::vector<std::pair<py::handle, const char*>> named{{args, F::parameters[I]}...};
            const int n = joint_count(named);
            return F(vec_arg<Dynamic>(args, F::parameters[I], n)...);
          }),
          py::kw_only(), py::arg(F::parameters[I])...);
  (cls.def_property_readonly(F::parameters[I], [](const F& f) { return to_numpy(std::get<I>(f.values())); }), ...);
  if constexpr (F::stiff) {
    cls.def(
        "advance",
        [](const F& f, py::handle v0, py::handle v1, py::handle w2, py::handle h, py::handle z) {
          const int n = f.nv();
          Eigen::VectorXd zz = vec_arg<Dynamic>(z, "z", n);
          f.advance(vec_arg<Dynamic>(v0, "v0", n), vec_arg<Dynamic>(v1, "v1", n), vec_arg<Dynamic>(w2, "w2", n),
                    check::positive(real_arg(h, "h"), "h"), zz);
          return to_numpy(zz);
        },
        py::arg("v0"), py::arg("v1"), py::arg("w2"), py::arg("h"), py::arg("z"),
        "z after time h of a step whose velocity goes from v0 to v1 (exponential update at the mid-point velocity).");
  }
  friction_methods<F>(cls);
}

template <template <int> class... F>
void bind_frictions(py::module_& m, nlhinf::FrictionList<F...>) {
  (bind_friction<F<Dynamic>>(m, F<Dynamic>::summary, std::make_index_sequence<F<Dynamic>::parameters.size()>{}), ...);
}

}  // namespace

void bind_models(py::module_& m) {
  py::class_<TwoLinkArm>(m, "TwoLinkArm", "The paper's 2-DOF arm (formulation §1).")
      .def(py::init([](py::handle m11, py::handle m12, py::handle m22, py::handle b, py::handle g1, py::handle g2) {
             return TwoLinkArm(real_arg(m11, "m11"), real_arg(m12, "m12"), real_arg(m22, "m22"), real_arg(b, "b"),
                               real_arg(g1, "g1"), real_arg(g2, "g2"));
           }),
           py::kw_only(), py::arg("m11"), py::arg("m12"), py::arg("m22"), py::arg("b"), py::arg("g1"), py::arg("g2"))
      .def_property_readonly("dof", &TwoLinkArm::nv)
      .def_property_readonly("m11", &TwoLinkArm::m11)
      .def_property_readonly("m12", &TwoLinkArm::m12)
      .def_property_readonly("m22", &TwoLinkArm::m22)
      .def_property_readonly("b", &TwoLinkArm::b)
      .def_property_readonly("g1", &TwoLinkArm::g1)
      .def_property_readonly("g2", &TwoLinkArm::g2)
      .def(
          "mass",
          [](const TwoLinkArm& a, py::handle q) {
            auto d = a.createData();
            return to_numpy(a.mass(d, vec_arg<2>(q, "q")));
          },
          py::arg("q"))
      .def(
          "coriolis",
          [](const TwoLinkArm& a, py::handle q, py::handle v) {
            auto d = a.createData();
            return to_numpy(a.coriolis(d, vec_arg<2>(q, "q"), vec_arg<2>(v, "v")));
          },
          py::arg("q"), py::arg("v"))
      .def(
          "gravity",
          [](const TwoLinkArm& a, py::handle q) {
            auto d = a.createData();
            return to_numpy(a.gravity(d, vec_arg<2>(q, "q")));
          },
          py::arg("q"))
      .def(
          "bias",
          [](const TwoLinkArm& a, py::handle q, py::handle v) {
            auto d = a.createData();
            return to_numpy(a.bias(d, vec_arg<2>(q, "q"), vec_arg<2>(v, "v")));
          },
          py::arg("q"), py::arg("v"), "C(q, v) v + G(q).")
      .def(
          "gravity_jacobian",
          [](const TwoLinkArm& a, py::handle q) {
            auto d = a.createData();
            return to_numpy(a.gravity_jacobian(d, vec_arg<2>(q, "q")));
          },
          py::arg("q"))
      .def(
          "potential_energy",
          [](const TwoLinkArm& a, py::handle q) {
            auto d = a.createData();
            return a.potential_energy(d, vec_arg<2>(q, "q"));
          },
          py::arg("q"));

  bind_frictions(m, nlhinf::FrictionModels{});
}

}  // namespace nlhinf_py
