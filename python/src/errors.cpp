// The module's exceptions. The C API never throws: every call returns a status and fills an
// axyb_error; here a failed status becomes a Python exception of the matching class carrying the
// record's fields as attributes.
#include <cstdio>
#include <cstring>
#include <new>

#include "binding.hpp"

namespace axyb_py
{

namespace
{

// The AXYB_DEGEN_* and AXYB_WARN_* bits by name, in bit order: the names axyb-solve's JSON uses.
struct Flag {
    unsigned bit;
    const char *name;
};
const Flag kDegenerate[] = {
    {AXYB_DEGEN_TOO_FEW_PAIRS, "too_few_pairs"}, {AXYB_DEGEN_SAME_AXIS, "same_axis"},
    {AXYB_DEGEN_NO_ROTATION, "no_rotation"},     {AXYB_DEGEN_HALF_TURN, "half_turn"},
    {AXYB_DEGEN_REPEATED, "repeated_rotations"}, {AXYB_DEGEN_ROT_RANK, "rotation_rank"},
    {AXYB_DEGEN_POS_RANK, "position_rank"}};
const Flag kWarnings[] = {{AXYB_WARN_NEAR_DEGENERATE, "near_degenerate"},
                          {AXYB_WARN_FRAME_CHANGE, "frame_change"},
                          {AXYB_WARN_OUTLIERS, "outliers"}};

template <size_t N> std::vector<std::string> names_of(unsigned bits, const Flag (&flags)[N])
{
    std::vector<std::string> out;
    unsigned known = 0;
    for (const Flag &f : flags) {
        known |= f.bit;
        if (bits & f.bit)
            out.emplace_back(f.name);
    }
    // A bit a newer libaxyb added: named by number rather than dropped.
    for (unsigned i = 0; i < 32; ++i)
        if ((bits & ~known) & (1u << i))
            out.push_back("bit" + std::to_string(i));
    return out;
}

py::object exception_class(const char *name)
{
    return py::module_::import("axyb").attr(name);
}

[[noreturn]] void raise_object(const py::object &exc)
{
    PyErr_SetObject(reinterpret_cast<PyObject *>(Py_TYPE(exc.ptr())), exc.ptr());
    throw py::error_already_set();
}

py::object new_class(py::module_ &m, const char *name, const char *doc, py::handle bases,
                     py::dict defaults)
{
    const std::string qualified = std::string("axyb.") + name;
    PyObject *cls = PyErr_NewExceptionWithDoc(qualified.c_str(), doc, bases.ptr(), nullptr);
    if (cls == nullptr)
        throw py::error_already_set();
    py::object c = py::reinterpret_steal<py::object>(cls);
    for (auto kv : defaults)
        py::setattr(c, kv.first, kv.second);
    m.attr(name) = c;
    return c;
}

} // namespace

std::vector<std::string> degenerate_names(unsigned bits)
{
    return names_of(bits, kDegenerate);
}

std::vector<std::string> warning_names(unsigned bits)
{
    return names_of(bits, kWarnings);
}

py::dict diagnostics_dict(const axyb_diagnostics &d)
{
    py::dict o;
    o["degenerate"] = py::cast(degenerate_names(d.degenerate));
    o["warnings"] = py::cast(warning_names(d.warnings));
    o["pairs"] = d.pairs;
    o["distinct_rotations"] = d.distinct_rotations;
    o["max_axis_spread"] = d.max_axis_spread;
    o["min_rel_angle"] = d.min_rel_angle;
    o["max_rel_angle"] = d.max_rel_angle;
    o["rot_sv_min"] = d.rot_sv_min;
    o["rot_sv_max"] = d.rot_sv_max;
    o["rot_cond"] = d.rot_cond;
    o["pos_sv_min"] = d.pos_sv_min;
    o["pos_sv_max"] = d.pos_sv_max;
    o["pos_cond"] = d.pos_cond;
    o["min_abs_a0"] = d.min_abs_a0;
    o["abs_y0"] = d.abs_y0;
    o["summary"] = std::string(d.summary, strnlen(d.summary, sizeof d.summary));
    return o;
}

void raise_input(const std::string &message, int index, int line)
{
    py::object e = exception_class("InputError")(message);
    e.attr("status") = axyb_status_name(AXYB_EINPUT);
    e.attr("index") = index >= 0 ? py::object(py::int_(index)) : py::object(py::none());
    e.attr("line") = line > 0 ? py::object(py::int_(line)) : py::object(py::none());
    raise_object(e);
}

void raise_status(const axyb_error &err, const std::string &prefix, const axyb_diagnostics *diag)
{
    const std::string message =
        prefix + std::string(err.message, strnlen(err.message, sizeof err.message));
    py::object e;
    switch (err.status) {
    case AXYB_ENOMEM:
        throw std::bad_alloc(); // pybind11 raises MemoryError
    case AXYB_EDEGENERATE: {
        e = exception_class("DegenerateError")(message);
        const std::vector<std::string> names =
            diag ? degenerate_names(diag->degenerate) : std::vector<std::string>();
        e.attr("condition") = names.empty() ? py::object(py::none()) : py::cast(names.front());
        e.attr("conditions") = py::tuple(py::cast(names));
        e.attr("diagnostics") = diag ? py::object(diagnostics_dict(*diag)) : py::object(py::none());
        break;
    }
    case AXYB_ENOCONVERGE:
        e = exception_class("ConvergenceError")(message);
        break;
    case AXYB_ECANCELLED: // no Python call takes a cancel callback: here only for completeness
        e = exception_class("Error")(message);
        break;
    default: // EINPUT, EPARSE, EINVAL: the caller's data or arguments
        e = exception_class("InputError")(message);
        e.attr("index") = err.index >= 0 ? py::object(py::int_(err.index)) : py::object(py::none());
        e.attr("line") = err.line > 0 ? py::object(py::int_(err.line)) : py::object(py::none());
        break;
    }
    e.attr("status") = axyb_status_name(err.status);
    raise_object(e);
}

void bind_errors(py::module_ &m)
{
    py::dict base_defaults;
    base_defaults["status"] = py::none();
    py::object error = new_class(m, "Error",
                                 "Base class of the errors axyb raises. `status` is the libaxyb "
                                 "status name ('input', 'degenerate', ...).",
                                 PyExc_Exception, base_defaults);

    py::dict input_defaults;
    input_defaults["index"] = py::none();
    input_defaults["line"] = py::none();
    new_class(m, "InputError",
              "Bad input: wrong shape, NaN/Inf, a rotation that is not orthonormal with det +1, "
              "an unknown name, a malformed model file. Also a ValueError. `index` is the 0-based "
              "pair (solve, check) or pose row (fk) the problem belongs to, or None; `line` the "
              "1-based line of a model file, or None. The message names both.",
              py::make_tuple(error, py::handle(PyExc_ValueError)), input_defaults);

    py::dict degen_defaults;
    degen_defaults["condition"] = py::none();
    degen_defaults["conditions"] = py::tuple();
    degen_defaults["diagnostics"] = py::none();
    new_class(m, "DegenerateError",
              "The pairs cannot determine X and Y (the paper's uniqueness theorems 3.1-3.3). "
              "`condition` is the first failing condition's name (e.g. 'same_axis': all relative "
              "rotations share one axis), `conditions` all of them, `diagnostics` the dict "
              "axyb.check gives.",
              error, degen_defaults);

    new_class(m, "ConvergenceError",
              "The maximum-likelihood refinement (method 'ml') did not converge; 'auto' falls "
              "back to the best linear estimate instead.",
              error, py::dict());
}

} // namespace axyb_py
