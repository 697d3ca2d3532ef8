// controller._core: the nanobind exposure of the compiled core (core.hpp), and nothing else: argument conversion
// from flat numpy arrays and dicts, the results back as dicts. No math here. The tick (step_pose, step_twist) runs
// its C++ work with the GIL released: it touches no Python object, so controllers stepped from several threads run
// in parallel (one controller is not to be stepped from two threads at once).

#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/pair.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/vector.h>

#include <string>
#include <vector>

#include "core.hpp"

namespace nb = nanobind;
using vkc::VKCCore;

namespace {

using Vec = nb::ndarray<const double, nb::ndim<1>, nb::c_contig, nb::device::cpu>;
using IVec = nb::ndarray<const int, nb::ndim<1>, nb::c_contig, nb::device::cpu>;
using Mat = nb::ndarray<const double, nb::ndim<2>, nb::c_contig, nb::device::cpu>;
using Mat33 = nb::ndarray<const double, nb::shape<3, 3>, nb::c_contig, nb::device::cpu>;
using Out = nb::ndarray<double, nb::ndim<1>, nb::c_contig, nb::device::cpu>;

template <typename A>
void check_len(const A& a, size_t n, const char* name) {
    if (a.shape(0) != n) throw nb::value_error((std::string(name) + ": wrong length").c_str());
}

template <typename T, typename A>
std::vector<T> to_vector(const A& a) {
    return std::vector<T>(a.data(), a.data() + a.size());
}

// a Python or numpy number (a bool is 0 or 1) as a double / an int
double number(nb::handle x) {
    const double v = PyFloat_AsDouble(x.ptr());
    if (v == -1.0 && PyErr_Occurred()) throw nb::python_error();
    return v;
}

int integer(nb::handle x) {
    const long v = PyLong_AsLong(x.ptr());
    if (v == -1 && PyErr_Occurred()) throw nb::python_error();
    return static_cast<int>(v);
}

// one number, or a sequence of them
std::vector<double> numbers(nb::handle v) {
    if (PyNumber_Check(v.ptr()) && !PySequence_Check(v.ptr())) return {number(v)};
    std::vector<double> out;
    for (nb::handle x : v) out.push_back(number(x));
    return out;
}

std::vector<int> ints(nb::handle v) {
    std::vector<int> out;
    for (nb::handle x : v) out.push_back(integer(x));
    return out;
}

// controller.qp_layout.QPLayout.core_arrays
vkc::LayoutSpec layout_spec(nb::dict d) {
    vkc::LayoutSpec L;
    L.n = integer(d["n"]);
    L.m = integer(d["m"]);
    L.indptr = ints(d["indptr"]);
    L.indices = ints(d["indices"]);
    L.constant_positions = ints(d["constant_positions"]);
    L.constant_values = numbers(d["constant_values"]);
    L.slack = ints(d["slack"]);
    for (auto [key, value] : d) {
        const std::string k = nb::cast<std::string>(key);
        if (k.rfind("row ", 0) == 0) L.rows[k.substr(4)] = integer(value);
        else if (k.rfind("var ", 0) == 0) L.vars[k.substr(4)] = integer(value);
        else if (k.rfind("block ", 0) == 0) L.blocks[k.substr(6)] = ints(value);
    }
    return L;
}

nb::object captured(const vkc::Captured& c) {
    if (!c.has) return nb::none();
    nb::dict d;
    d["P"] = c.P, d["q"] = c.q, d["A"] = c.A, d["l"] = c.l, d["u"] = c.u;
    d["A_indices"] = c.A_indices;
    d["A_indptr"] = c.A_indptr;
    d["x"] = c.x.empty() ? nb::none() : nb::cast(c.x);
    d["y"] = c.y.empty() ? nb::none() : nb::cast(c.y);
    return d;
}

}  // namespace

NB_MODULE(_core, m) {
    m.doc() = "vkc-gym's compiled controller tick (see controller/native.py)";
    m.attr("RESET_SIZE") = vkc::RESET_SIZE;
    m.attr("OUT_QDOT") = vkc::OUT_QDOT;
    m.attr("CONFIG_KEYS") = vkc::config_keys();
#ifdef VKC_HAVE_EIQUADPROG
    m.attr("QP_SOLVERS") = std::vector<std::string>{"osqp", "eiquadprog"};
#else
    m.attr("QP_SOLVERS") = std::vector<std::string>{"osqp"};
#endif
    std::vector<std::string> parts(vkc::PART_NAMES, vkc::PART_NAMES + vkc::N_PARTS);
    m.attr("PARTS") = parts;
    nb::class_<VKCCore>(m, "VKCCore")
        // The arm model (controller.native._make_core): joint k's parent, type code, axis and placement (R row-major,
        // p); the two tool frames' parent joint and placement; arm_q/arm_v; T_bt (R row-major, p); the limits
        .def("__init__",
             [](VKCCore* self, IVec parents, IVec types, Mat axes, Mat placements, IVec frame_parents,
                Mat frame_placements, IVec arm_q, IVec arm_v, Vec T_bt, Vec q_lower, Vec q_upper, Vec v_max) {
                 vkc::ArmModelSpec s;
                 s.parents = to_vector<int>(parents), s.types = to_vector<int>(types);
                 if (axes.shape(1) != 3 || placements.shape(1) != 12 || frame_placements.shape(1) != 12)
                     throw nb::value_error("axes: 3 numbers per joint, placements: 12 per joint or frame");
                 s.axes = to_vector<double>(axes), s.placements = to_vector<double>(placements);
                 s.frame_parents = to_vector<int>(frame_parents);
                 s.frame_placements = to_vector<double>(frame_placements);
                 s.arm_q = to_vector<int>(arm_q), s.arm_v = to_vector<int>(arm_v);
                 s.T_bt = to_vector<double>(T_bt), s.q_lower = to_vector<double>(q_lower);
                 s.q_upper = to_vector<double>(q_upper), s.v_max = to_vector<double>(v_max);
                 new (self) VKCCore(s);
             })
        .def_prop_ro("n_arm", &VKCCore::n_arm)
        .def_prop_ro("nq", &VKCCore::nq)
        .def_prop_ro("out_size", &VKCCore::out_size)
        .def("set_differential_base", &VKCCore::set_differential_base)
        .def("set_layout", [](VKCCore& c, const std::string& name, nb::dict d) { c.set_layout(name, layout_spec(d)); })
        .def("set_master", [](VKCCore& c, int arm, nb::dict d) { c.set_master(arm, layout_spec(d)); })
        .def("set_settings",
             [](VKCCore& c, nb::dict d) {
                 std::vector<std::pair<std::string, double>> s;
                 for (auto [k, v] : d) s.emplace_back(nb::cast<std::string>(k), number(v));
                 c.set_settings(s);
             })
        .def("set_config",
             [](VKCCore& c, nb::dict d) {
                 vkc::ConfigValues v;
                 for (auto [key, value] : d) {
                     const std::string k = nb::cast<std::string>(key);
                     if (nb::isinstance<nb::str>(value)) v.words[k] = nb::cast<std::string>(value);
                     else v.numbers[k] = numbers(value);
                 }
                 c.set_config(v);
             })
        .def("reset",
             [](VKCCore& c, Vec q, Out out) {
                 check_len(q, c.nq(), "q");
                 check_len(out, vkc::RESET_SIZE, "out");
                 c.reset(q.data(), out.data());
             })
        .def("set_relative",
             [](VKCCore& c, Vec p, Vec R) {
                 check_len(p, 3, "p_e1e2");
                 check_len(R, 9, "R_e1e2");
                 c.set_relative(p.data(), R.data());
             })
        .def("set_chi0",
             [](VKCCore& c, Vec chi0, Vec gamma0, Vec gamma_v0) {
                 check_len(chi0, 6, "chi0");
                 check_len(gamma0, 2, "gamma0");
                 check_len(gamma_v0, 2, "gamma_v0");
                 c.set_chi0(chi0.data(), gamma0.data(), gamma_v0.data());
             })
        .def("set_constants",
             [](VKCCore& c, Vec relaxation, double gamma_floor, double vkc_det_floor) {
                 c.set_constants(to_vector<double>(relaxation), gamma_floor, vkc_det_floor);
             })
        // One tick with a PoseTask (p_wv, R_tv, v_wv, ω_tv): the flag; out: the OUT_* layout of core.hpp
        .def("step_pose",
             [](VKCCore& c, Vec q, Vec p_wv, Mat33 R_tv, Vec v_wv, Vec omega_tv, double dt, Out out) {
                 check_len(q, c.nq(), "q");
                 check_len(p_wv, 3, "p_wv");
                 check_len(v_wv, 3, "v_wv");
                 check_len(omega_tv, 3, "omega_tv");
                 check_len(out, c.out_size(), "out");
                 double task[18];
                 for (int i = 0; i < 3; i++) {
                     task[i] = p_wv(i), task[12 + i] = v_wv(i), task[15 + i] = omega_tv(i);
                     for (int j = 0; j < 3; j++) task[3 + 3 * i + j] = R_tv(i, j);
                 }
                 const double* qd = q.data();
                 double* o = out.data();
                 nb::gil_scoped_release release;  // pure C++ from here: no Python object is touched
                 return c.step(qd, 0, task, dt, o);
             })
        // One tick with a VelocityTask (kind 1, V_bv) or an AdmittanceTask (kind 2, h_v); see step_pose
        .def("step_twist",
             [](VKCCore& c, Vec q, int kind, Vec twist, double dt, Out out) {
                 check_len(q, c.nq(), "q");
                 check_len(twist, 6, "twist");
                 check_len(out, c.out_size(), "out");
                 if (kind != 1 && kind != 2) throw nb::value_error("kind: 1 (VelocityTask) or 2 (AdmittanceTask)");
                 const double *qd = q.data(), *td = twist.data();
                 double* o = out.data();
                 nb::gil_scoped_release release;  // pure C++ from here: no Python object is touched
                 return c.step(qd, kind, td, dt, o);
             })
        .def("attempt", &VKCCore::attempt)
        .def("status", &VKCCore::status)
        .def("set_capture", &VKCCore::set_capture)
        .def("qp_data",
             [](VKCCore& c) {
                 VKCCore::QPData q = c.qp_data();
                 nb::dict d;
                 d["qp1"] = captured(q.qp1);
                 d["qp2"] = captured(q.qp2);
                 d["gradient"] = q.gradient;
                 d["gradient_coefficients"] =
                     q.gradient_coefficients.empty() ? nb::none() : nb::cast(q.gradient_coefficients);
                 return d;
             })
        .def("set_profile", &VKCCore::set_profile)
        .def("profile", [](const VKCCore& c) {
            const vkc::Profile& p = c.profile();
            nb::dict d;
            for (int i = 0; i < vkc::N_PARTS; i++) d[vkc::PART_NAMES[i]] = p.ns[i];
            d["ticks"] = p.ticks;
            return d;
        });
}
