// The Python module nlhinf._urdf: arms from URDF files with Pinocchio's dynamics
// (arm/pinocchio.hpp), their plants with every friction model, the H∞ regulator and the friction
// observer on them (bind_family.hpp), PD + gravity and PID, and the closed loop and the batch — the
// same C++ code as nlhinf._core's 2-DOF arm, instantiated once for a run-time joint count.
//
// Everything that includes Pinocchio is in this one translation unit (each such unit takes
// about a minute and a half to compile). The friction models are nlhinf._core's classes
// (pybind11 shares registered types between modules); nlhinf._core is imported first.
#include "../bind_baseline_table.hpp"
#include "../bind_family.hpp"
#include "../bind_tracking.hpp"
#include "nlhinf/arm/pinocchio_urdf.hpp"

namespace nlhinf_py {

using Arm = nlhinf::PinocchioArm;
using VecX = Eigen::VectorXd;

// The registry of this module's controllers (nlhinf._core has its own for its plants).
template <int N>
std::vector<Recognizer<N>>& controller_registry() {
  static std::vector<Recognizer<N>> r;
  return r;
}
template std::vector<Recognizer<Dynamic>>& controller_registry<Dynamic>();

template <int N>
AnyController<N> any_controller(py::handle controller, const std::string& name) {
  for (const auto& recognize : controller_registry<N>())
    if (auto c = recognize(controller)) return *c;
  throw py::type_error(name +
                       ": must be a controller of nlhinf._urdf for a URDF arm's plant (UrdfDahlHinfRegulator, "
                       "UrdfLuGreHinfRegulator, UrdfPDGravity, UrdfPID, UrdfDahlFrictionObserverPD, ...), got " +
                       std::string(py::str(py::type::handle_of(controller).attr("__name__"))));
}
template AnyController<Dynamic> any_controller<Dynamic>(py::handle, const std::string&);

namespace {

std::vector<std::string> names_arg(py::handle h, const std::string& name) {
  if (py::isinstance<py::str>(h) || !py::isinstance<py::sequence>(h))
    throw py::type_error(name + ": must be a list of joint names (str)");
  std::vector<std::string> out;
  py::sequence seq = py::reinterpret_borrow<py::sequence>(h);
  for (std::size_t i = 0; i < seq.size(); ++i) out.push_back(str_arg(seq[i], name + "[" + std::to_string(i) + "]"));
  return out;
}

std::vector<std::pair<std::string, double>> locked_arg(py::handle h) {
  if (py::isinstance<py::str>(h) || !py::isinstance<py::sequence>(h))
    throw py::type_error("locked: must be a list of (joint name, position) pairs");
  std::vector<std::pair<std::string, double>> out;
  py::sequence seq = py::reinterpret_borrow<py::sequence>(h);
  for (std::size_t i = 0; i < seq.size(); ++i) {
    const std::string idx = "locked[" + std::to_string(i) + "]";
    py::object item = seq[i];
    if (py::isinstance<py::str>(item) || !py::isinstance<py::sequence>(item) || py::len(item) != 2)
      throw py::type_error(idx + ": must be a (joint name, position) pair");
    const std::string joint = str_arg(item[py::int_(0)], idx + "[0]");
    out.emplace_back(joint, real_arg(item[py::int_(1)], "locked[" + joint + "]"));
  }
  return out;
}

void bind_arm(py::module_& m) {
  py::class_<Arm>(m, "UrdfArm", "A fixed-base arm read from a URDF file; dynamics by Pinocchio (arm/pinocchio.hpp).")
      .def(py::init([](py::handle path, py::handle joints, py::handle locked, py::handle gravity, py::object scale) {
             const std::string p = str_arg(path, "path");
             const auto j = names_arg(joints, "joints");
             const auto l = locked_arg(locked);
             const Eigen::Vector3d g = vec_arg<3>(gravity, "gravity");
             VecX s;
             if (!scale.is_none())
               s = vec_arg<Dynamic>(scale, "inertia_scale",
                                    static_cast<int>(checked_array(scale, "inertia_scale", -1, -1).shape(0)));
             py::gil_scoped_release release;
             return Arm::from_urdf(p, j, l, g, s);
           }),
           py::kw_only(), py::arg("path"), py::arg("joints"), py::arg("locked"), py::arg("gravity"),
           py::arg("inertia_scale") = py::none())
      .def_property_readonly("dof", &Arm::nv)
      .def_property_readonly("joint_names", &Arm::joint_names)
      .def_property_readonly("continuous",
                             [](const Arm& a) {
                               std::vector<bool> c;
                               for (int i = 0; i < a.nv(); ++i) c.push_back(a.continuous(i));
                               return c;
                             })
      .def_property_readonly("lower_limit", [](const Arm& a) { return to_numpy(a.lower_limit()); })
      .def_property_readonly("upper_limit", [](const Arm& a) { return to_numpy(a.upper_limit()); })
      .def_property_readonly("effort_limit", [](const Arm& a) { return to_numpy(a.effort_limit()); })
      .def_property_readonly("velocity_limit", [](const Arm& a) { return to_numpy(a.velocity_limit()); })
      .def_property_readonly("damping", [](const Arm& a) { return to_numpy(a.damping()); })
      .def_property_readonly("coulomb_friction", [](const Arm& a) { return to_numpy(a.coulomb_friction()); })
      .def_property_readonly("gravity_vector", [](const Arm& a) { return to_numpy(a.gravity_vector()); })
      .def_property_readonly("body_masses",
                             [](const Arm& a) {
                               VecX out(a.nv());
                               for (int i = 0; i < a.nv(); ++i) out[i] = a.body_mass(i);
                               return to_numpy(out);
                             })
      .def(
          "mass",
          [](const Arm& a, py::handle q) {
            auto d = a.createData();
            return to_numpy(a.mass(d, vec_arg<Dynamic>(q, "q", a.nv())));
          },
          py::arg("q"))
      .def(
          "coriolis",
          [](const Arm& a, py::handle q, py::handle v) {
            auto d = a.createData();
            return to_numpy(a.coriolis(d, vec_arg<Dynamic>(q, "q", a.nv()), vec_arg<Dynamic>(v, "v", a.nv())));
          },
          py::arg("q"), py::arg("v"))
      .def(
          "gravity",
          [](const Arm& a, py::handle q) {
            auto d = a.createData();
            return to_numpy(a.gravity(d, vec_arg<Dynamic>(q, "q", a.nv())));
          },
          py::arg("q"))
      .def(
          "bias",
          [](const Arm& a, py::handle q, py::handle v) {
            auto d = a.createData();
            return to_numpy(a.bias(d, vec_arg<Dynamic>(q, "q", a.nv()), vec_arg<Dynamic>(v, "v", a.nv())));
          },
          py::arg("q"), py::arg("v"), "C(q, v) v + G(q).")
      .def(
          "gravity_jacobian",
          [](const Arm& a, py::handle q) {
            auto d = a.createData();
            return to_numpy(a.gravity_jacobian(d, vec_arg<Dynamic>(q, "q", a.nv())));
          },
          py::arg("q"))
      .def(
          "potential_energy",
          [](const Arm& a, py::handle q) {
            auto d = a.createData();
            return a.potential_energy(d, vec_arg<Dynamic>(q, "q", a.nv()));
          },
          py::arg("q"));
}

}  // namespace

}  // namespace nlhinf_py

PYBIND11_MODULE(_urdf, m) {
  namespace py = pybind11;
  using namespace nlhinf_py;
  py::module_::import("nlhinf._core");  // the friction classes
  m.doc() = "nlhinf with Pinocchio: arms from URDF files, their plants, controllers and the closed loop";
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const nlhinf::ArgumentError& e) {
      try {
        raise_parameter_error(e.name(), e.value(), e.rule());
      } catch (py::error_already_set& err) {
        err.restore();
      }
    }
  });
  bind_arm(m);
  bind_family<Arm>(m, "Urdf", "nlhinf._urdf", nlhinf::FrictionModels{});
  bind_pd_gravity<Arm>(m, "UrdfPDGravity");
  bind_pid<Arm>(m, "UrdfPID");
  bind_adrc<Arm>(m, "UrdfADRC");
  bind_baseline_table<Arm>(m);
  bind_tracking<Arm>(m, "UrdfTracking");
}
