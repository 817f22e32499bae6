// dffd's Python module (the extension dffd._dffd; python/dffd/__init__.py re-exports it): numpy
// arrays in and out, the core's calls with the GIL released, the fit through the host layer's
// one call (dffd/simple.h), so that it gives the bits of `dffd fit`.
//
// Inputs: coordinates are float64 arrays of shape (n, 3), indices uint32 (taken as they are) or
// another integer type (converted, each checked against its range); a C-contiguous float64 or
// uint32 array is used in place, without a copy. A wrong dtype raises TypeError, a wrong shape or a
// non-finite value ValueError, a failing status of the library dffd.Error (a RuntimeError) with
// the status's message.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "dffd/align.h"
#include "dffd/delaunay.h"
#include "dffd/dffd.h"
#include "dffd/fit.h"
#include "dffd/io/mesh.h"
#include "dffd/io/pp.h"
#include "dffd/levels.h"
#include "dffd/platform.h"
#include "dffd/sibson.h"
#include "dffd/simple.h"
#include "dffd/simplify.h"
#include "dffd/version.h"

namespace py = pybind11;

namespace {

PyObject* g_error = nullptr;  // dffd.Error

// Raises dffd.Error: "<what>: <status name>: <message> (<item> <index>)" with attributes status
// (the dffd_status value, or None for a file error), status_name and message.
[[noreturn]] void raise_error(const std::string& what, int status, const char* status_name, const std::string& detail) {
    std::string msg = what;
    if (status_name && *status_name) msg += std::string(": ") + status_name;
    if (!detail.empty() && detail != (status_name ? status_name : "")) msg += ": " + detail;
    py::object type = py::reinterpret_borrow<py::object>(g_error);
    py::object exc = type(msg);
    exc.attr("status") = status == 1 ? py::none() : py::object(py::int_(status));
    exc.attr("status_name") = py::str(status_name ? status_name : "io");
    exc.attr("message") = py::str(detail);
    PyErr_SetObject(g_error, exc.ptr());
    throw py::error_already_set();
}

std::string describe(const dffd_error& e) {
    std::string m = e.message ? e.message : "";
    if (e.item != DFFD_ITEM_NONE) {
        m += std::string(" (") + dffd_error_item_str(e.item) + " " + std::to_string(e.index);
        if (e.item2 != DFFD_ITEM_NONE) m += std::string(", ") + dffd_error_item_str(e.item2) + " " + std::to_string(e.index2);
        m += ")";
    }
    return m;
}

[[noreturn]] void raise_status(const std::string& what, dffd_status s, const dffd_error* e = nullptr) {
    raise_error(what, (int)s, dffd_status_str(s), e ? describe(*e) : std::string());
}

[[noreturn]] void raise_io(const std::string& message) { raise_error(message, 1, nullptr, ""); }

// Heap memory for an arena (zero-filled, aligned), freed with its owner.
struct Memory {
    void* data = nullptr;
    size_t size = 0;
    dffd_arena arena{};
    Memory() = default;
    explicit Memory(size_t bytes) { reset(bytes); }
    Memory(const Memory&) = delete;
    Memory& operator=(const Memory&) = delete;
    ~Memory() { dffd_platform_free(data); }
    bool reset(size_t bytes) {
        dffd_platform_free(data);
        data = dffd_platform_alloc(bytes);
        size = data ? bytes : 0;
        dffd_arena_init(&arena, data, size);
        return data != nullptr;
    }
};

void no_memory(size_t bytes) {
    PyErr_SetString(PyExc_MemoryError, ("dffd: cannot allocate " + std::to_string(bytes) + " bytes").c_str());
    throw py::error_already_set();
}

// ---- array arguments ------------------------------------------------------------------------

std::string shape_str(const py::array& a) {
    std::string s = "(";
    for (py::ssize_t i = 0; i < a.ndim(); ++i) s += (i ? ", " : "") + std::to_string(a.shape(i));
    return s + (a.ndim() == 1 ? ",)" : ")");
}

py::array as_array(py::handle obj, const char* name) {
    if (obj.is_none()) throw py::type_error(std::string(name) + " must be an array, not None");
    if (py::isinstance<py::array>(obj)) return py::reinterpret_borrow<py::array>(obj);
    py::module_ np = py::module_::import("numpy");
    try {
        return np.attr("asarray")(obj);
    } catch (py::error_already_set&) {
        throw py::type_error(std::string(name) + " must be an array");
    }
}

// float64 coordinates of shape (n, cols) (or (n,) with cols 1), contiguous (a copy only when not),
// every value finite.
struct Doubles {
    py::array keep;
    const double* p = nullptr;
    uint32_t n = 0;  // rows
};

Doubles as_doubles(py::handle obj, const char* name, py::ssize_t cols, bool allow_empty = false, bool finite = true) {
    py::array a = as_array(obj, name);
    if (a.dtype().kind() != 'f' || a.itemsize() != 8)
        throw py::type_error(std::string(name) + " must be a float64 array, not " +
                             std::string(py::str(a.dtype())) + " (convert it with .astype(numpy.float64))");
    const bool vec = cols == 1;
    if (vec ? a.ndim() != 1 : (a.ndim() != 2 || a.shape(1) != cols))
        throw py::value_error(std::string(name) + " must have shape " +
                              (vec ? std::string("(n,)") : "(n, " + std::to_string(cols) + ")") + ", not " +
                              shape_str(a));
    if (!allow_empty && a.shape(0) == 0) throw py::value_error(std::string(name) + " is empty");
    if (a.shape(0) >= (py::ssize_t)(1u << 30)) throw py::value_error(std::string(name) + ": too many rows (at most 2^30)");
    if (!(a.flags() & py::array::c_style)) a = py::module_::import("numpy").attr("ascontiguousarray")(a);
    Doubles d;
    d.p = static_cast<const double*>(a.data());
    d.n = (uint32_t)a.shape(0);
    if (finite)
        for (size_t i = 0; i < (size_t)a.size(); ++i)
            if (!std::isfinite(d.p[i]))
                throw py::value_error(std::string(name) + "[" + std::to_string(i / (size_t)cols) + "] is not finite (" +
                                      std::to_string(d.p[i]) + ")");
    d.keep = a;
    return d;
}

// Indices of shape (n, cols) into [0, bound): uint32 contiguous in place, other integer types
// converted; each checked.
struct Indices {
    py::array keep;
    std::vector<uint32_t> converted;
    const uint32_t* p = nullptr;
    uint32_t n = 0;
};

Indices as_indices(py::handle obj, const char* name, py::ssize_t cols, uint64_t bound, bool allow_empty = false) {
    py::array a = as_array(obj, name);
    const char kind = a.dtype().kind();
    if (kind != 'i' && kind != 'u')
        throw py::type_error(std::string(name) + " must be an integer array (uint32, int32, int64, ...), not " +
                             std::string(py::str(a.dtype())));
    if (a.ndim() != 2 || a.shape(1) != cols)
        throw py::value_error(std::string(name) + " must have shape (n, " + std::to_string(cols) + "), not " + shape_str(a));
    if (!allow_empty && a.shape(0) == 0) throw py::value_error(std::string(name) + " is empty");
    if (a.shape(0) >= (py::ssize_t)(1u << 30)) throw py::value_error(std::string(name) + ": too many rows (at most 2^30)");
    Indices r;
    r.n = (uint32_t)a.shape(0);
    const size_t count = (size_t)a.size();
    auto bad = [&](size_t i, long long v) {
        throw py::value_error(std::string(name) + "[" + std::to_string(i / (size_t)cols) + "] holds the index " +
                              std::to_string(v) + ", out of range 0.." + std::to_string((long long)bound - 1));
    };
    if (kind == 'u' && a.itemsize() == 4) {
        if (!(a.flags() & py::array::c_style)) a = py::module_::import("numpy").attr("ascontiguousarray")(a);
        r.p = static_cast<const uint32_t*>(a.data());
        for (size_t i = 0; i < count; ++i)
            if (r.p[i] >= bound) bad(i, r.p[i]);
        r.keep = a;
        return r;
    }
    py::array_t<long long> ll = py::module_::import("numpy").attr("ascontiguousarray")(a, "int64");
    if (kind == 'u' && a.itemsize() == 8) {
        // uint64 beyond int64 would wrap: compare as unsigned.
        py::array_t<unsigned long long> u = py::module_::import("numpy").attr("ascontiguousarray")(a, "uint64");
        for (size_t i = 0; i < count; ++i)
            if (u.data()[i] >= bound) bad(i, (long long)u.data()[i]);
    }
    r.converted.resize(count);
    for (size_t i = 0; i < count; ++i) {
        const long long v = ll.data()[i];
        if (v < 0 || (unsigned long long)v >= bound) bad(i, v);
        r.converted[i] = (uint32_t)v;
    }
    r.p = r.converted.data();
    return r;
}

py::array_t<double> new_points(size_t n, const double* src, size_t cols = 3) {
    py::array_t<double> a({(py::ssize_t)n, (py::ssize_t)cols});
    if (src && n) std::memcpy(a.mutable_data(), src, sizeof(double) * cols * n);
    return a;
}

py::array_t<uint32_t> new_indices(size_t n, const uint32_t* src, size_t cols) {
    py::array_t<uint32_t> a({(py::ssize_t)n, (py::ssize_t)cols});
    if (src && n) std::memcpy(a.mutable_data(), src, sizeof(uint32_t) * cols * n);
    return a;
}

uint32_t threads_arg(const py::object& threads) {
    if (threads.is_none()) return dffd_platform_cpus();
    const long long t = threads.cast<long long>();
    if (t < 1 || t > 256) throw py::value_error("threads must be an integer in 1..256 (or None: one per CPU)");
    return (uint32_t)t;
}

// (k, 12) or (k, 3, 4) cameras into k x 12 contiguous doubles.
Doubles as_cameras(py::handle obj) {
    py::array a = as_array(obj, "cameras");
    if (a.ndim() == 3 && a.shape(1) == 3 && a.shape(2) == 4 && a.dtype().kind() == 'f' && a.itemsize() == 8)
        a = a.attr("reshape")(a.shape(0), 12);
    return as_doubles(a, "cameras", 12);
}

// (k, 4) 2D observations 'vertex camera u v' (vertex and camera integral).
std::vector<dffd_obs2d> as_obs2d(py::handle obj, uint32_t n_vertices, uint32_t n_cameras) {
    Doubles d = as_doubles(obj, "observations2d", 4);
    std::vector<dffd_obs2d> out(d.n);
    for (uint32_t i = 0; i < d.n; ++i) {
        const double* r = d.p + 4 * (size_t)i;
        if (!(r[0] >= 0 && r[0] < n_vertices && r[0] == std::floor(r[0])))
            throw py::value_error("observations2d[" + std::to_string(i) + "]: the vertex " + std::to_string(r[0]) +
                                  " is not an index of the model (0.." + std::to_string(n_vertices - 1) + ")");
        if (!(r[1] >= 0 && r[1] < n_cameras && r[1] == std::floor(r[1])))
            throw py::value_error("observations2d[" + std::to_string(i) + "]: the camera " + std::to_string(r[1]) +
                                  " is not an index of the cameras (" + std::to_string(n_cameras) + " of them)");
        out[i] = {(uint32_t)r[0], (uint32_t)r[1], r[2], r[3]};
    }
    return out;
}

// ---- the binding ------------------------------------------------------------------------------

struct Binding {
    Memory mem;
    dffd_binding b{};
};

py::bytes binding_save(const Binding& B) {
    std::string out(dffd_binding_serialized_size(&B.b), '\0');
    size_t written = 0;
    const dffd_status s = dffd_binding_save(&B.b, reinterpret_cast<unsigned char*>(&out[0]), out.size(), &written);
    if (s != DFFD_OK) raise_status("Binding.save", s);
    out.resize(written);
    return py::bytes(out);
}

Binding* binding_load_raw(const unsigned char* data, size_t size) {
    dffd_binding_limits need;
    dffd_error e;
    dffd_status s = dffd_binding_peek(data, size, &need, &e);
    if (s != DFFD_OK) raise_status("load: corrupt binding", s, &e);
    if (need.max_entries == 0) need.max_entries = 1;
    const size_t bytes = dffd_binding_size(&need);
    if (bytes == 0) raise_error("load: corrupt binding", (int)DFFD_ERR_CORRUPT, dffd_status_str(DFFD_ERR_CORRUPT),
                                "inconsistent counts in the header");
    std::unique_ptr<Binding> B(new Binding());
    if (!B->mem.reset(bytes + DFFD_ARENA_ALIGN)) no_memory(bytes);
    s = dffd_binding_init(&B->b, &B->mem.arena, &need);
    if (s != DFFD_OK) raise_status("load", s);
    s = dffd_binding_load(&B->b, data, size, &e);
    if (s != DFFD_OK) raise_status("load: corrupt binding", s, &e);
    return B.release();
}

Binding* binding_load(const py::bytes& data) {
    char* p = nullptr;
    py::ssize_t n = 0;
    if (PYBIND11_BYTES_AS_STRING_AND_SIZE(data.ptr(), &p, &n) != 0) throw py::error_already_set();
    return binding_load_raw(reinterpret_cast<const unsigned char*>(p), (size_t)n);
}

py::array_t<double> binding_deform(const Binding& B, py::handle D) {
    Doubles d = as_doubles(D, "D", 3);
    const dffd_binding& b = B.b;
    if (d.n != b.n_controls && d.n != b.n_mesh_controls)
        throw py::value_error("D must have one row per control point (" + std::to_string(b.n_controls) +
                              ", the corners included) or per control-mesh vertex (" +
                              std::to_string(b.n_mesh_controls) + "), not " + std::to_string(d.n));
    std::vector<double> full;
    const double* dp = d.p;
    if (d.n != b.n_controls) {
        full.assign(3 * (size_t)b.n_controls, 0.0);
        std::memcpy(full.data(), d.p, sizeof(double) * 3 * d.n);
        dp = full.data();
    }
    py::array_t<double> out({(py::ssize_t)b.n_vertices, (py::ssize_t)3});
    double* o = out.mutable_data();
    dffd_status s;
    {
        py::gil_scoped_release nogil;
        s = dffd_deform(&b, dp, o);
    }
    if (s != DFFD_OK) raise_status("Binding.deform", s);
    return out;
}

Binding* freeze(py::handle V, py::handle F, py::handle C, double box_scale, bool corners) {
    Doubles v = as_doubles(V, "V", 3);
    Indices f = F.is_none() ? Indices() : as_indices(F, "F", 3, v.n, true);
    Doubles c = as_doubles(C, "C", 3);
    if (!(box_scale > 1.0)) throw py::value_error("box_scale must be a number > 1");
    if (!corners && c.n < 4) throw py::value_error("without the corners at least 4 control points, spanning a volume, are needed");
    if ((uint64_t)c.n + 8 >= (1u << 30)) throw py::value_error("C: too many control points");
    dffd_freeze_options opt;
    dffd_freeze_options_default(&opt);
    opt.box_scale = box_scale;
    opt.add_corners = corners ? 1 : 0;
    dffd_binding_limits bl;
    bl.max_vertices = v.n;
    bl.max_controls = c.n + (corners ? 8 : 0);
    bl.max_triangles = f.n;
    dffd_sibson_limits sl;
    dffd_freeze_sibson_limits(&sl, &bl);
    const uint64_t entries = (uint64_t)v.n * sl.max_neighbors;
    bl.max_entries = entries > 0x7fffffff ? 0x7fffffff : (uint32_t)entries;
    const size_t bytes = dffd_binding_size(&bl) + dffd_sibson_size(&sl) + 2 * DFFD_ARENA_ALIGN;
    // The binding's memory and the freeze's workspace in one buffer; the binding keeps it.
    std::unique_ptr<Binding> B(new Binding());
    if (!B->mem.reset(bytes)) no_memory(bytes);
    dffd_sibson sib;
    dffd_status s = dffd_binding_init(&B->b, &B->mem.arena, &bl);
    if (s == DFFD_OK) s = dffd_sibson_init(&sib, &B->mem.arena, &sl);
    if (s != DFFD_OK) raise_status("freeze: init", s);
    dffd_error e;
    {
        py::gil_scoped_release nogil;
        s = dffd_freeze(&B->b, &sib, v.p, v.n, f.p, f.n, c.p, c.n, &opt, &e);
    }
    if (s != DFFD_OK) raise_status("freeze", s, &e);
    return B.release();
}

// ---- geometry -------------------------------------------------------------------------------

py::array_t<uint32_t> delaunay(py::handle P) {
    Doubles p = as_doubles(P, "points", 3);
    dffd_delaunay_limits limits;
    dffd_delaunay_limits_default(&limits, p.n);
    dffd_delaunay dt;
    Memory mem;
    dffd_status s = DFFD_OK;
    std::vector<uint32_t> tets;
    {
        py::gil_scoped_release nogil;
        for (int attempt = 0; attempt < 4; ++attempt) {
            const size_t bytes = dffd_delaunay_size(&limits);
            if (!mem.reset(bytes)) {
                s = DFFD_ERR_CAPACITY;
                break;
            }
            s = dffd_delaunay_init(&dt, &mem.arena, &limits);
            if (s != DFFD_OK) break;
            s = dffd_delaunay_build(&dt, p.p, p.n);
            if (s != DFFD_ERR_CAPACITY) break;
            const uint64_t more = 2ull * limits.max_tets;
            limits.max_tets = more > 0x3fffffff ? 0x3fffffff : (uint32_t)more;
            limits.max_cavity = limits.max_cavity * 4 > limits.max_tets ? limits.max_tets : limits.max_cavity * 4;
        }
        if (s == DFFD_OK) {
            tets.reserve(4 * (size_t)dt.n_finite_tets);
            for (uint32_t t = 0; t < dt.slots_used; ++t) {
                if (dffd_delaunay_is_free(&dt, t) || dffd_delaunay_is_infinite(&dt, t)) continue;
                for (unsigned k = 0; k < 4; ++k)
                    tets.push_back(dffd_delaunay_input_index(&dt, dffd_delaunay_tet_vertex(&dt, t, k)));
            }
        }
    }
    if (s == DFFD_ERR_DEGENERATE)
        raise_error("delaunay", (int)s, dffd_status_str(s), "fewer than 4 affinely independent points");
    if (s != DFFD_OK) raise_status("delaunay", s);
    return new_indices(tets.size() / 4, tets.data(), 4);
}

py::tuple sibson(py::handle Cs, py::handle Q) {
    Doubles c = as_doubles(Cs, "controls", 3);
    Doubles q = as_doubles(Q, "queries", 3);
    const uint32_t k = c.n;
    const size_t m = q.n;
    dffd_sibson_limits limits;
    dffd_sibson_limits_default(&limits, k);
    dffd_sibson sib;
    Memory mem;
    dffd_status s = DFFD_OK, bad = DFFD_OK;
    size_t bad_query = 0;
    py::array_t<double> W({(py::ssize_t)m, (py::ssize_t)k});
    py::array_t<bool> inside({(py::ssize_t)m});
    double* w = W.mutable_data();
    bool* in = inside.mutable_data();
    {
        py::gil_scoped_release nogil;
        std::vector<uint32_t> idx;
        std::vector<double> wt;
        for (int attempt = 0; attempt < 6; ++attempt) {
            if (!mem.reset(dffd_sibson_size(&limits))) {
                s = DFFD_ERR_CAPACITY;
                break;
            }
            s = dffd_sibson_init(&sib, &mem.arena, &limits);
            if (s != DFFD_OK) break;
            s = dffd_sibson_build(&sib, c.p, k);
            bool grow = s == DFFD_ERR_CAPACITY;
            bad = DFFD_OK;
            if (s == DFFD_OK) {
                const uint32_t cap = limits.max_neighbors;
                idx.assign(cap, 0);
                wt.assign(cap, 0.0);
                std::memset(w, 0, sizeof(double) * m * k);
                for (size_t i = 0; i < m && !grow && bad == DFFD_OK; ++i) {
                    uint32_t count = 0;
                    double vol = 0;
                    const dffd_status si = dffd_sibson_query(&sib, q.p + 3 * i, idx.data(), wt.data(), cap, &count, &vol);
                    in[i] = si == DFFD_OK;
                    if (si == DFFD_OK)
                        for (uint32_t j = 0; j < count; ++j) w[i * k + idx[j]] = wt[j];
                    else if (si == DFFD_ERR_CAPACITY)
                        grow = true;
                    else if (si != DFFD_ERR_OUTSIDE) {
                        bad = si;
                        bad_query = i;
                    }
                }
            }
            if (!grow) break;
            const bool more = limits.max_neighbors < k || limits.max_tets < 0x1fffffff;
            if (!more || attempt == 5) {
                s = DFFD_ERR_CAPACITY;
                break;
            }
            limits.max_tets = limits.max_tets * 2 > 0x1fffffff ? 0x1fffffff : limits.max_tets * 2;
            limits.max_cavity = limits.max_cavity * 4 > limits.max_tets ? limits.max_tets : limits.max_cavity * 4;
            limits.max_neighbors = limits.max_neighbors * 4 > k ? k : limits.max_neighbors * 4;
        }
    }
    if (s == DFFD_ERR_DEGENERATE)
        raise_error("sibson", (int)s, dffd_status_str(s), "fewer than 4 affinely independent control points");
    if (s != DFFD_OK) raise_status("sibson", s);
    if (bad != DFFD_OK) raise_error("sibson", (int)bad, dffd_status_str(bad), "query " + std::to_string(bad_query));
    return py::make_tuple(W, inside);
}

py::tuple controls(py::handle V, py::handle F, long long n, double min_angle) {
    Doubles v = as_doubles(V, "V", 3);
    Indices f = as_indices(F, "F", 3, v.n);
    if (n < 4 || n >= (long long)v.n) throw py::value_error("n must be in 4..(the model's vertices - 1)");
    if (!(min_angle >= 0 && min_angle <= 50)) throw py::value_error("min_angle must be in 0..50 degrees");
    dffd_simplify_options opt;
    dffd_simplify_options_default(&opt);
    opt.target_vertices = (uint32_t)n;
    opt.min_angle_deg = min_angle;
    dffd_simplify_limits limits = {v.n, f.n};
    const size_t bytes = dffd_simplify_size(&limits);
    Memory mem;
    if (!bytes || !mem.reset(bytes)) no_memory(bytes);
    dffd_simplify sm;
    dffd_error e;
    dffd_status s = dffd_simplify_init(&sm, &mem.arena, &limits);
    if (s != DFFD_OK) raise_status("controls: init", s);
    {
        py::gil_scoped_release nogil;
        s = dffd_simplify_run(&sm, v.p, v.n, f.p, f.n, &opt, &e);
    }
    if (s != DFFD_OK) raise_status("controls", s, &e);
    return py::make_tuple(new_points(sm.n_out_vertices, sm.out_xyz), new_indices(sm.n_out_triangles, sm.out_tri, 3));
}

py::dict align_report(const dffd_align_report& r, const char* mode, const dffd_similarity& T) {
    py::dict d;
    d["mode"] = mode;
    d["pairs"] = r.pairs;
    d["iterations"] = r.iterations;
    d["scale"] = T.scale;
    d["rms_before"] = r.rms_before;
    d["rms_after"] = r.rms_after;
    d["median_after"] = r.median_after;
    d["condition"] = r.condition;
    d["termination"] = r.termination;
    return d;
}

// MeshLab picked points matched by name, each model pick snapped to its nearest vertex (ties: the
// lowest index), as `dffd align --pp-model --pp-target`: into landmark rows 'vertex x y z'.
std::vector<double> pp_landmarks(const Doubles& v, const std::string& a_path, const std::string& b_path) {
    std::vector<dffd_io::PickedPoint> a, b;
    std::vector<std::pair<size_t, size_t>> pairs;
    std::string err;
    if (!dffd_io::read_pp(a_path, a, err) || !dffd_io::read_pp(b_path, b, err) ||
        !dffd_io::match_pp(a, a_path, b, b_path, pairs, err))
        raise_io(err);
    std::vector<double> rows;
    for (const auto& pr : pairs) {
        const double* q = a[pr.first].xyz;
        size_t best = 0;
        double best_d = INFINITY;
        for (size_t k = 0; k < v.n; ++k) {
            double d = 0;
            for (int c = 0; c < 3; ++c) d += (v.p[3 * k + c] - q[c]) * (v.p[3 * k + c] - q[c]);
            if (d < best_d) {
                best_d = d;
                best = k;
            }
        }
        rows.push_back((double)best);
        rows.insert(rows.end(), b[pr.second].xyz, b[pr.second].xyz + 3);
    }
    if (rows.size() < 12)
        throw py::value_error(a_path + " and " + b_path + ": " + std::to_string(rows.size() / 4) +
                              " matched picked points, need at least 3");
    return rows;
}

py::tuple align(py::handle V, py::handle F, py::handle points, py::handle landmarks, py::handle observations2d,
                py::handle cameras, const py::object& pp_model, const py::object& pp_target, bool scale,
                const py::object& threads) {
    Doubles v = as_doubles(V, "V", 3);
    const int modes = (points.is_none() ? 0 : 1) + (landmarks.is_none() ? 0 : 1) + (observations2d.is_none() ? 0 : 1) +
                      (pp_model.is_none() && pp_target.is_none() ? 0 : 1);
    if (modes != 1)
        throw py::value_error("align: give exactly one of points, landmarks, observations2d (+ cameras), "
                              "pp_model (+ pp_target)");
    if (observations2d.is_none() != cameras.is_none())
        throw py::value_error("align: observations2d and cameras go together");
    if (pp_model.is_none() != pp_target.is_none()) throw py::value_error("align: pp_model and pp_target go together");
    py::object pp_rows;
    if (!pp_model.is_none()) {
        std::vector<double> rows = pp_landmarks(v, py::str(pp_model), py::str(pp_target));
        pp_rows = new_points(rows.size() / 4, rows.data(), 4);
        landmarks = pp_rows;
    }
    dffd_similarity T;
    dffd_similarity_identity(&T);
    dffd_align_report rep;
    std::memset(&rep, 0, sizeof rep);
    dffd_status s = DFFD_OK;
    const char* mode = "";
    if (!points.is_none()) {
        mode = "points";
        if (F.is_none()) throw py::value_error("align(points=...): the model's triangles F are needed (ICP to the surface)");
        Indices f = as_indices(F, "F", 3, v.n);
        Doubles p = as_doubles(points, "points", 3);
        const uint32_t nthreads = threads_arg(threads);
        dffd_platform_pool* pool = nthreads > 1 ? dffd_platform_pool_create(nthreads) : nullptr;
        dffd_parallel par = dffd_platform_pool_parallel(pool);
        dffd_icp_limits l{p.n, v.n, f.n, pool ? par.workers : 1u};
        const size_t bytes = dffd_icp_size(&l);
        Memory mem;
        if (!bytes || !mem.reset(bytes + DFFD_ARENA_ALIGN)) {
            dffd_platform_pool_destroy(pool);
            no_memory(bytes);
        }
        dffd_icp icp;
        s = dffd_icp_init(&icp, &mem.arena, &l);
        if (s == DFFD_OK) {
            dffd_icp_options o;
            dffd_icp_options_default(&o);
            o.with_scale = scale ? 1 : 0;
            o.parallel = pool ? &par : nullptr;
            py::gil_scoped_release nogil;
            s = dffd_icp_run(&icp, v.p, v.n, f.p, f.n, p.p, p.n, &o, nullptr, &T, &rep);
        }
        dffd_platform_pool_destroy(pool);
        if (s == DFFD_ERR_DEGENERATE)
            raise_error("align", (int)s, dffd_status_str(s),
                        "fewer than 3 points, the points or the model collinear, or too few points near the model");
    } else if (!landmarks.is_none()) {
        mode = pp_model.is_none() ? "landmarks3d" : "pp";
        Doubles l = as_doubles(landmarks, "landmarks", 4);
        if (l.n < 3) throw py::value_error("landmarks: " + std::to_string(l.n) + " pairs, need at least 3");
        std::vector<double> from, to;
        for (uint32_t i = 0; i < l.n; ++i) {
            const double* r = l.p + 4 * (size_t)i;
            if (!(r[0] >= 0 && r[0] < v.n && r[0] == std::floor(r[0])))
                throw py::value_error("landmarks[" + std::to_string(i) + "]: the vertex " + std::to_string(r[0]) +
                                      " is not an index of the model");
            const size_t k = (size_t)r[0];
            from.insert(from.end(), v.p + 3 * k, v.p + 3 * k + 3);
            to.insert(to.end(), r + 1, r + 4);
        }
        s = dffd_align_landmarks(from.data(), to.data(), nullptr, l.n, scale ? 1 : 0, &T, &rep);
        if (s == DFFD_ERR_DEGENERATE)
            raise_error("align", (int)s, dffd_status_str(s),
                        "degenerate landmarks: the model points or the targets are collinear or coincident");
    } else {
        mode = "landmarks2d";
        Doubles cams = as_cameras(cameras);
        std::vector<dffd_obs2d> obs = as_obs2d(observations2d, v.n, cams.n);
        if (obs.size() < 4) throw py::value_error("observations2d: " + std::to_string(obs.size()) + " picks, need at least 4");
        std::vector<double> pts, pix;
        std::vector<uint32_t> cam_of;
        bool several = false;
        for (const auto& o : obs) {
            pts.insert(pts.end(), v.p + 3 * (size_t)o.vertex, v.p + 3 * (size_t)o.vertex + 3);
            pix.push_back(o.u);
            pix.push_back(o.v);
            cam_of.push_back(o.camera);
            several = several || o.camera != obs[0].camera;
        }
        dffd_pick_options o;
        dffd_pick_options_default(&o);
        o.with_scale = scale && several;
        {
            py::gil_scoped_release nogil;
            s = dffd_align_picks(pts.data(), pix.data(), cam_of.data(), (uint32_t)obs.size(), cams.p, cams.n, &o,
                                 nullptr, &T, &rep);
        }
    }
    if (s != DFFD_OK) raise_status("align", s);
    py::array_t<double> moved({(py::ssize_t)v.n, (py::ssize_t)3});
    dffd_similarity_apply_points(&T, v.p, v.n, moved.mutable_data());
    py::array_t<double> M({(py::ssize_t)4, (py::ssize_t)4});
    dffd_similarity_to_matrix(&T, M.mutable_data());
    return py::make_tuple(moved, M, align_report(rep, mode, T));
}

// ---- the fit --------------------------------------------------------------------------------

py::dict final_dict(const dffd_fit_report& r) {
    py::dict d;
    d["median_distance"] = r.median_final;
    d["rms_distance"] = r.rms_final;
    d["mean_distance"] = r.mean_final;
    d["p90_distance"] = r.p90_final;
    d["p95_distance"] = r.p95_final;
    d["max_distance"] = r.max_final;
    d["landmark_rms"] = r.landmark_rms_final;
    d["inverted"] = r.inverted_final;
    d["cost"] = r.cost_final;
    d["attach_s"] = r.final_attach_seconds;
    return d;
}

py::dict iteration_dict(const dffd_fit_iteration& it, uint32_t level, uint32_t i) {
    py::dict d;
    d["level"] = level;
    d["iteration"] = i;
    d["median_distance"] = it.median_distance;
    d["rms_distance"] = it.rms_distance;
    d["mean_weight"] = it.mean_weight;
    d["landmark_rms"] = it.landmark_rms;
    d["inverted"] = it.inverted;
    d["lambda"] = it.lambda;
    d["cost_before"] = it.cost_before;
    d["cost_after"] = it.cost_after;
    d["lm_steps"] = it.lm_steps;
    d["lm_accepted"] = it.lm_accepted;
    d["fold_halvings"] = it.fold_halvings;
    d["fold_stiffenings"] = it.fold_stiffenings;
    d["motion"] = it.motion;
    d["termination"] = dffd_fit_termination_str(it.termination);
    d["attach_s"] = it.attach_seconds;
    d["assemble_s"] = it.assemble_seconds;
    d["solve_s"] = it.solve_seconds;
    return d;
}

py::tuple fit(py::handle V, py::handle F, py::handle CV, py::handle CF, py::handle points, const py::object& lam,
              const py::object& iterations, const std::string& weights, const py::object& levels,
              const std::string& refine, py::handle observations2d, py::handle cameras, double weight2d,
              py::handle landmarks, double landmark_weight, py::handle point_weights, py::handle point_normals,
              double lambda_final, const std::string& folds, const py::object& threads, bool with_binding, py::handle mask,
              py::handle binding, const py::object& isolated, const py::object& isolated_k) {
    Doubles v = as_doubles(V, "V", 3);
    Indices f = as_indices(F, "F", 3, v.n);
    Doubles c = as_doubles(CV, "CV", 3);
    Indices cf = CF.is_none() ? Indices() : as_indices(CF, "CF", 3, c.n, true);
    Doubles p = points.is_none() ? Doubles() : as_doubles(points, "points", 3, true);
    dffd_simple_options so;
    dffd_simple_options_default(&so);
    if (weights == "robust") so.fit.kernel = DFFD_FIT_KERNEL_ROBUST;
    else if (weights == "exp") so.fit.kernel = DFFD_FIT_KERNEL_EXP;
    else if (weights == "none") so.fit.kernel = DFFD_FIT_KERNEL_NONE;
    else throw py::value_error("weights must be 'robust', 'exp' or 'none', not '" + weights + "'");
    if (!lam.is_none() && !(py::isinstance<py::str>(lam) && lam.cast<std::string>() == "auto")) {
        const double l = lam.cast<double>();
        if (!(l >= 0) || !std::isfinite(l)) throw py::value_error("lam must be a finite number >= 0 (or None: auto)");
        so.lambda_auto = 0;
        so.fit.lambda = l;
    }
    if (!iterations.is_none()) {
        std::vector<long long> its;
        if (py::isinstance<py::int_>(iterations)) its.push_back(iterations.cast<long long>());
        else its = iterations.cast<std::vector<long long>>();
        if (its.empty() || its.size() > DFFD_LEVELS_MAX)
            throw py::value_error("iterations must be an integer or a list of one per level (at most 4)");
        for (size_t k = 0; k < its.size(); ++k) {
            if (its[k] < 0 || its[k] > DFFD_FIT_MAX_ITERATIONS)
                throw py::value_error("iterations must be integers in 0..64");
            so.iterations[k] = (uint32_t)its[k];
        }
        so.n_iterations = (uint32_t)its.size();
    }
    if (!levels.is_none()) {
        const long long L = levels.cast<long long>();
        if (L < 1 || L > DFFD_LEVELS_MAX) throw py::value_error("levels must be an integer in 1..4 (or None: the default)");
        so.n_levels = (uint32_t)L;
    }
    if (refine == "subdivide") so.refine = DFFD_LEVELS_SUBDIVIDE;
    else if (refine == "simplify") so.refine = DFFD_LEVELS_SIMPLIFY;
    else throw py::value_error("refine must be 'subdivide' or 'simplify', not '" + refine + "'");
    if (!(weight2d >= 0) || !std::isfinite(weight2d)) throw py::value_error("weight2d must be a finite number >= 0");
    if (!(landmark_weight >= 0) || !std::isfinite(landmark_weight))
        throw py::value_error("landmark_weight must be a finite number >= 0");
    if (!(lambda_final >= 0) || !std::isfinite(lambda_final)) throw py::value_error("lambda_final must be a number >= 0");
    so.fit.weight2d = weight2d;
    so.fit.landmark_weight = landmark_weight;
    so.fit.lambda_final = lambda_final;
    if (folds == "local") so.fit.fold_guard = DFFD_FIT_FOLDS_LOCAL;
    else if (folds == "stiffen") so.fit.fold_guard = DFFD_FIT_FOLDS_STIFFEN;
    else if (folds == "halve") so.fit.fold_guard = DFFD_FIT_FOLDS_HALVE;
    else if (folds == "allow") so.fit.fold_guard = DFFD_FIT_FOLDS_ALLOW;
    else throw py::value_error("folds must be 'local', 'stiffen', 'halve' or 'allow', not '" + folds + "'");
    if (!isolated.is_none()) {  // None: the core's default
        const double iso = isolated.cast<double>();
        if (!(iso == 0 || (iso >= 1 && std::isfinite(iso)))) throw py::value_error("isolated must be 0 (off) or a number >= 1");
        so.fit.isolated_factor = iso;
    }
    if (!isolated_k.is_none()) {
        const long long ik = isolated_k.cast<long long>();
        if (ik < 1 || ik > DFFD_FIT_ISOLATED_MAX_K) throw py::value_error("isolated_k must be an integer in 1..32");
        so.fit.isolated_k = (uint32_t)ik;
    }
    so.threads = threads_arg(threads);
    if (observations2d.is_none() != cameras.is_none())
        throw py::value_error("observations2d and cameras go together");

    dffd_fit_data data;
    dffd_fit_data_default(&data);
    data.points = p.p;
    data.n_points = p.n;
    Doubles cams;
    std::vector<dffd_obs2d> obs;
    if (!observations2d.is_none()) {
        cams = as_cameras(cameras);
        obs = as_obs2d(observations2d, v.n, cams.n);
        data.obs2d = obs.data();
        data.n_obs2d = (uint32_t)obs.size();
        data.cameras = cams.p;
        data.n_cameras = cams.n;
    }
    if (data.n_points == 0 && data.n_obs2d == 0)
        throw py::value_error("fit: no observations: give points (n, 3) or observations2d with cameras");
    Doubles pw, pn;
    if (!point_weights.is_none()) {
        pw = as_doubles(point_weights, "point_weights", 1);
        if (pw.n != p.n)
            throw py::value_error("point_weights has " + std::to_string(pw.n) + " values for " + std::to_string(p.n) + " points");
        for (uint32_t i = 0; i < pw.n; ++i)
            if (!(pw.p[i] >= 0)) throw py::value_error("point_weights[" + std::to_string(i) + "] is negative");
        data.point_weights = pw.p;
    }
    if (!point_normals.is_none()) {
        pn = as_doubles(point_normals, "point_normals", 3);
        if (pn.n != p.n)
            throw py::value_error("point_normals has " + std::to_string(pn.n) + " rows for " + std::to_string(p.n) + " points");
        data.point_normals = pn.p;
    }
    std::vector<dffd_fit_landmark> lms;
    if (!landmarks.is_none()) {
        Doubles l = as_doubles(landmarks, "landmarks", 4);
        for (uint32_t i = 0; i < l.n; ++i) {
            const double* r = l.p + 4 * (size_t)i;
            if (!(r[0] >= 0 && r[0] < v.n && r[0] == std::floor(r[0])))
                throw py::value_error("landmarks[" + std::to_string(i) + "]: the vertex " + std::to_string(r[0]) +
                                      " is not an index of the model");
            dffd_fit_landmark lm{};
            lm.vertex[0] = lm.vertex[1] = lm.vertex[2] = (uint32_t)r[0];
            lm.bary[0] = 1.0;
            for (int a = 0; a < 3; ++a) lm.target[a] = r[1 + a];
            lm.weight = 1.0;
            lms.push_back(lm);
        }
        data.landmarks = lms.data();
        data.n_landmarks = (uint32_t)lms.size();
    }

    std::vector<uint8_t> allowed;
    if (!mask.is_none()) {
        py::array m1 = as_array(mask, "mask");
        Indices ex = as_indices(m1.attr("reshape")(-1, 1), "mask", 1, f.n, true);
        allowed.assign(f.n, 1);
        for (uint32_t i = 0; i < ex.n; ++i) allowed[ex.p[i]] = 0;
        if (f.n && ex.n && std::find(allowed.begin(), allowed.end(), (uint8_t)1) == allowed.end())
            throw py::value_error("mask: every triangle of the model is masked out: none may attract the data");
        data.triangle_mask = allowed.data();
    }
    if (!binding.is_none()) {
        const Binding& B = binding.cast<const Binding&>();
        if (!levels.is_none() && so.n_levels > 1) throw py::value_error("binding: a reused binding fits one level (levels=1)");
        so.binding = &B.b;
    }
    dffd_simple* h = dffd_simple_create();
    if (!h) no_memory(sizeof(void*));
    struct Guard {
        dffd_simple* h;
        ~Guard() { dffd_simple_destroy(h); }
    } guard{h};
    dffd_error e;
    dffd_status s;
    {
        py::gil_scoped_release nogil;
        s = dffd_simple_run(h, v.p, v.n, f.p, f.n, c.p, c.n, cf.p, cf.n, &data, &so, &e);
    }
    const dffd_simple_info& info = *dffd_simple_get_info(h);
    if (s != DFFD_OK)
        raise_status(std::string("fit (") + dffd_simple_stage_str(info.stage) + ")", s, &e);
    uint32_t nv = 0, nc = 0;
    const double* fitted = dffd_simple_vertices(h, &nv);
    const double* disp = dffd_simple_displacements(h, &nc);
    const dffd_levels_report& rep = *dffd_simple_report(h);
    py::dict r;
    r["format"] = "dffd fit report 2";
    r["vertices"] = nv;
    r["controls"] = nc;
    r["observations"] = data.n_points;
    r["isolated"] = rep.level[0].isolated;
    r["observations2d"] = data.n_obs2d;
    r["landmarks"] = data.n_landmarks;
    r["lambda"] = info.lambda;
    r["weights"] = weights;
    r["weight2d"] = weight2d;
    r["scale"] = rep.level[0].scale;
    r["freeze_s"] = info.freeze_seconds;
    r["fit_s"] = info.fit_seconds;
    r["workers"] = info.workers;
    r["degenerate_control_facets"] = rep.level[0].degenerate_control_facets;
    py::list lv, its;
    for (uint32_t k = 0; k < rep.n_levels; ++k) {
        py::dict l;
        l["level"] = k + 1;
        l["control_vertices"] = rep.controls[k];
        l["iterations"] = rep.level[k].iterations;
        l["final"] = final_dict(rep.level[k]);
        lv.append(l);
        for (uint32_t i = 0; i < rep.level[k].iterations; ++i) its.append(iteration_dict(rep.level[k].it[i], k + 1, i + 1));
    }
    r["levels"] = lv;
    r["iterations"] = its;
    r["final"] = final_dict(rep.level[rep.n_levels ? rep.n_levels - 1 : 0]);
    if (with_binding) {
        const dffd_binding* b = dffd_simple_binding(h);
        std::vector<unsigned char> bytes(dffd_binding_serialized_size(b));
        size_t written = 0;
        const dffd_status bs = dffd_binding_save(b, bytes.data(), bytes.size(), &written);
        if (bs != DFFD_OK) raise_status("fit: saving the binding", bs);
        r["binding"] = py::cast(binding_load_raw(bytes.data(), written), py::return_value_policy::take_ownership);
    }
    return py::make_tuple(new_points(nv, fitted), new_points(nc, disp), r);
}

// ---- files ----------------------------------------------------------------------------------

py::tuple read_mesh(const std::string& path) {
    dffd_io::Mesh m;
    std::string err;
    bool ok;
    {
        py::gil_scoped_release nogil;
        ok = dffd_io::read_mesh(path, m, err);
    }
    if (!ok) raise_io(err);
    return py::make_tuple(new_points(m.vertex_count(), m.xyz.data()), new_indices(m.triangle_count(), m.tri.data(), 3));
}

py::array_t<double> read_points(const std::string& path) {
    dffd_io::Mesh m;
    std::string err;
    bool ok;
    {
        py::gil_scoped_release nogil;
        ok = dffd_io::read_points(path, m, err);
    }
    if (!ok) raise_io(err);
    return new_points(m.vertex_count(), m.xyz.data());
}

void write_mesh(const std::string& path, py::handle V, py::handle F) {
    Doubles v = as_doubles(V, "V", 3, true);
    Indices f = F.is_none() ? Indices() : as_indices(F, "F", 3, v.n, true);
    if (!dffd_io::can_write_mesh(path))
        throw py::value_error(path + ": the name must end in a mesh format's extension (.obj, .ply, .off, .xyz)");
    dffd_io::Mesh m;
    m.xyz.assign(v.p, v.p + 3 * (size_t)v.n);
    if (f.n) m.tri.assign(f.p, f.p + 3 * (size_t)f.n);
    std::string err;
    bool ok;
    {
        py::gil_scoped_release nogil;
        ok = dffd_io::write_mesh(path, m, err);
    }
    if (!ok) raise_io(err);
}

}  // namespace

PYBIND11_MODULE(_dffd, mod) {
    mod.doc() = "dffd: Dirichlet free-form deformation fits of triangle meshes to 3D data (numpy interface)";
    mod.attr("__version__") = DFFD_VERSION_STRING;
    g_error = PyErr_NewExceptionWithDoc(
        "dffd.Error",
        "A failure reported by the dffd library (a RuntimeError). Attributes: status (the dffd_status "
        "value, negative; None for a file error), status_name ('invalid argument', 'degenerate geometry', "
        "...; 'io' for a file error) and message (what was wrong).",
        PyExc_RuntimeError, nullptr);
    if (!g_error) throw py::error_already_set();
    mod.attr("Error") = py::handle(g_error);

    py::class_<Binding>(mod, "Binding",
                        "The Sibson coordinates of a model's vertices with respect to control points (dffd freeze): "
                        "deform() moves the model by control displacements; save() gives the binding file's bytes "
                        "(the format of 'dffd freeze -o'), load() reads them back.")
        .def_property_readonly("n_vertices", [](const Binding& B) { return B.b.n_vertices; },
                               "model vertices (rows of the binding)")
        .def_property_readonly("n_controls", [](const Binding& B) { return B.b.n_controls; },
                               "control points, the 8 box corners (and every level's) included")
        .def_property_readonly("n_mesh_controls", [](const Binding& B) { return B.b.n_mesh_controls; },
                               "the control mesh's vertices (the first control points; level 1's for a fit by levels)")
        .def_property_readonly("n_levels", [](const Binding& B) { return B.b.n_levels; },
                               "levels (1 for a freeze; a coarse-to-fine fit's merged binding has one per level)")
        .def_property_readonly("controls", [](const Binding& B) { return new_points(B.b.n_controls, B.b.control_rest); },
                               "the control points' rest positions, (n_controls, 3) (a copy)")
        .def("deform", &binding_deform, py::arg("D"),
             "deform(D) -> V: the model moved by control displacements D, float64 of shape (n_controls, 3) or "
             "(n_mesh_controls, 3) (the corners then stay put); V has shape (n_vertices, 3).")
        .def("save", &binding_save, "save() -> bytes: the binding file (as 'dffd freeze -o' writes it).");

    mod.def("load", &binding_load, py::arg("data"),
            "load(data: bytes) -> Binding: a binding from the bytes of a binding file (Binding.save, 'dffd freeze'); "
            "dffd.Error on a corrupt or truncated file.");
    mod.def("freeze", &freeze, py::arg("V"), py::arg("F").none(true), py::arg("C"), py::arg("box_scale") = 1.1,
            py::arg("corners") = true,
            "freeze(V, F, C, box_scale=1.1, corners=True) -> Binding: the Sibson coordinates of the model's "
            "vertices V (n, 3) with respect to the control points C (m, 3) plus, with corners, the 8 corners of the "
            "bounding box of both enlarged by box_scale (as 'dffd freeze'). F (k, 3), or None, is kept with the "
            "binding for the fit.");
    mod.def("delaunay", &delaunay, py::arg("points"),
            "delaunay(points) -> tets: the 3D Delaunay triangulation of points (n, 3) float64: uint32 (t, 4), four "
            "0-based point indices per finite tetrahedron, positively oriented (exact predicates). Of equal points the "
            "one of lowest index is used.");
    mod.def("sibson", &sibson, py::arg("controls"), py::arg("queries"),
            "sibson(controls, queries) -> (W, inside): the Sibson (natural neighbour) coordinates of each query with "
            "respect to the control points, dense: W (q, m) float64, each row summing to 1 inside the hull; inside "
            "(q,) bool, False for a query outside or on the convex hull (its row 0).");
    mod.def("controls", &controls, py::arg("V"), py::arg("F"), py::arg("n"), py::arg("min_angle") = 15.0,
            "controls(V, F, n, min_angle=15) -> (CV, CF): an automatic control mesh of about n vertices approximating "
            "the model, by quadric-error edge collapse (as 'dffd controls -n').");
    mod.def("align", &align, py::arg("V"), py::arg("F") = py::none(), py::kw_only(), py::arg("points") = py::none(),
            py::arg("landmarks") = py::none(), py::arg("observations2d") = py::none(), py::arg("cameras") = py::none(),
            py::arg("pp_model") = py::none(), py::arg("pp_target") = py::none(), py::arg("scale") = true,
            py::arg("threads") = py::none(),
            "align(V, F=None, *, points=None, landmarks=None, observations2d=None, cameras=None, pp_model=None, "
            "pp_target=None, scale=True, threads=None) -> (moved, matrix, report): the similarity x' = s R x + t that "
            "brings the model onto the data (as 'dffd align'), in one of four modes: points (k, 3), a robust ICP to a "
            "cloud (F needed; threads: its workers, the same result with any number); landmarks (k, 4) rows 'vertex x "
            "y z', the closed form from at least 3 pairs; observations2d (k, 4) rows 'vertex camera u v' with cameras "
            "(c, 3, 4) or (c, 12), the pose from at least 4 picks (the scale only with two cameras or more); pp_model "
            "and pp_target, two MeshLab picked-points files matched by name (each model pick snapped to its nearest "
            "vertex). scale=False: rigid. moved (n, 3), matrix (4, 4), report a dict.");
    mod.def("fit", &fit, py::arg("V"), py::arg("F"), py::arg("CV"), py::arg("CF"), py::arg("points"), py::kw_only(),
            py::arg("lam") = py::none(), py::arg("iterations") = py::none(), py::arg("weights") = "robust",
            py::arg("levels") = py::none(), py::arg("refine") = "subdivide", py::arg("observations2d") = py::none(),
            py::arg("cameras") = py::none(), py::arg("weight2d") = 1.0, py::arg("landmarks") = py::none(),
            py::arg("landmark_weight") = 1.0, py::arg("point_weights") = py::none(),
            py::arg("point_normals") = py::none(), py::arg("lambda_final") = 0.0, py::arg("folds") = "local",
            py::arg("threads") = py::none(), py::arg("with_binding") = false, py::arg("mask") = py::none(),
            py::arg("binding") = py::none(), py::arg("isolated") = py::none(), py::arg("isolated_k") = py::none(),
            "fit(V, F, CV, CF, points, *, lam=None, iterations=None, weights='robust', levels=None, "
            "refine='subdivide', observations2d=None, cameras=None, weight2d=1.0, landmarks=None, "
            "landmark_weight=1.0, point_weights=None, point_normals=None, lambda_final=0.0, folds='local', "
            "threads=None, with_binding=False, mask=None, binding=None, isolated=None, isolated_k=None) -> "
            "(vertices, displacements, report)\n\n"
            "The DFFD fit of the model (V (n, 3), F (t, 3)) to 3D points (k, 3), moving the control mesh (CV, CF; CF "
            "may be None: no regulariser, one level): exactly 'dffd fit' with the same options, the same bits. "
            "lam: the stiffness (None: auto, 0.5 sqrt(k / 10^4)); iterations: one number or one per level (None: 3 then 1, and up to 5 more at the last level while the median distance falls by over 10 percent an iteration or the model moves by over 0.004 of its size, RMS over its vertices); weights: 'robust', "
            "'exp' (the paper's) or 'none'; folds: 'local' (the stiffness doubled around the folds while a solve would "
            "turn a model triangle over, then as 'stiffen'), 'stiffen' (lambda doubled while a solve would turn a model triangle "
            "over), 'halve' (the steps halved) or 'allow' (the paper's); levels: 1..4 (None: the default, two when the control mesh is coarse); "
            "observations2d (j, 4) rows 'vertex camera u v' with cameras (c, 3, 4); landmarks (l, 4) rows 'vertex x y "
            "z'; point_weights (k,), point_normals (k, 3); mask: indices of model triangles that may not attract "
            "points (as 'dffd fit --mask'); isolated, isolated_k: the points whose isolated_k-th nearest other point is "
            "further than isolated times the median of that distance are left out (outliers away from the surfaces; "
            "None: the defaults, 2.5 and 8; 0: none; report['isolated'] counts them; as 'dffd fit --isolated'); binding: a Binding frozen for V and CV (dffd.freeze(V, F, CV)) to reuse "
            "(one level, as 'dffd fit --binding'); threads: workers (None: one per CPU; the same bits with "
            "any number). Returns the fitted vertices (n, 3), the control displacements (one row per control point of "
            "the fit's binding, levels merged) and the report as a dict (the fields of 'dffd fit --report'; "
            "with_binding=True adds report['binding'], a Binding that deforms V with the displacements into the "
            "fit).");
    mod.def("read_mesh", &read_mesh, py::arg("path"),
            "read_mesh(path) -> (V, F): a triangle mesh (OBJ, OFF, PLY; polygons fan-triangulated) through dffd's "
            "readers: V float64 (n, 3), F uint32 (t, 3). dffd.Error naming the file and line when it is malformed.");
    mod.def("read_points", &read_points, py::arg("path"),
            "read_points(path) -> V: a point set (xyz text, or a mesh's vertices) as float64 (n, 3).");
    mod.def("write_mesh", &write_mesh, py::arg("path"), py::arg("V"), py::arg("F") = py::none(),
            "write_mesh(path, V, F=None): writes a mesh (the format from the extension: .obj, .ply, .off, .xyz) "
            "atomically, as the command-line tool writes it (the same bytes).");
}
