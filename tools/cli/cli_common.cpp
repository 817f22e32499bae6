// dffd command-line tool: argument scanning, exit codes, buffers, outputs, bindings (cli.h).
#include "cli.h"

#include <cctype>
#include <cstdarg>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <system_error>

#include "dffd/closest.h"
#include "dffd/io/file.h"
#include "dffd/platform.h"

namespace dffd_cli {

int exit_code_for(dffd_status s) {
    switch (s) {
        case DFFD_OK: return kExitOk;
        case DFFD_ERR_CAPACITY: return kExitCapacity;
        case DFFD_ERR_DEGENERATE:
        case DFFD_ERR_OUTSIDE: return kExitGeometry;
        case DFFD_ERR_NUMERIC: return kExitNumeric;
        case DFFD_ERR_INVALID_ARGUMENT:
        case DFFD_ERR_CORRUPT: return kExitInput;
        case DFFD_ERR_STATE: return kExitNumeric;
    }
    return kExitNumeric;
}

int fail(const char* cmd, int code, const std::string& message) {
    std::fprintf(stderr, "dffd %s: %s\n", cmd, message.c_str());
    return code;
}

bool Args::has(const std::string& name) const {
    for (const auto& o : options)
        if (o.first == name) return true;
    return false;
}

std::string Args::get(const std::string& name, const std::string& fallback) const {
    std::string v = fallback;
    for (const auto& o : options)
        if (o.first == name) v = o.second;
    return v;
}

static bool contains(const std::vector<std::string>& v, const std::string& s) {
    for (const auto& x : v)
        if (x == s) return true;
    return false;
}

bool parse_args(int argc, char** argv, int first, const std::vector<std::string>& with_value,
                const std::vector<std::string>& flags, Args& out, std::string& err) {
    for (int i = first; i < argc; ++i) {
        std::string a = argv[i];
        // An empty file name would only surface later as a message naming nothing.
        if (a.empty()) {
            err = "empty argument";
            return false;
        }
        if (a.size() > 1 && a[0] == '-' && !(a.size() > 1 && (std::isdigit((unsigned char)a[1]) || a[1] == '.'))) {
            std::string value;
            const size_t eq = a.find('=');
            bool inline_value = false;
            if (a.compare(0, 2, "--") == 0 && eq != std::string::npos) {
                value = a.substr(eq + 1);
                a = a.substr(0, eq);
                inline_value = true;
            }
            if (contains(flags, a)) {
                if (inline_value) {
                    err = "option " + a + " takes no value";
                    return false;
                }
                out.options.emplace_back(a, "");
            } else if (contains(with_value, a)) {
                if (!inline_value) {
                    if (i + 1 >= argc) {
                        err = "option " + a + " needs a value";
                        return false;
                    }
                    value = argv[++i];
                }
                if (value.empty()) {
                    err = "option " + a + " has an empty value";
                    return false;
                }
                out.options.emplace_back(a, value);
            } else {
                err = "unknown option " + a;
                return false;
            }
        } else {
            out.positional.push_back(a);
        }
    }
    return true;
}

int parse_command(const char* cmd, const char* help, int argc, char** argv, const std::vector<std::string>& with_value,
                  std::vector<std::string> flags, Args& args) {
    flags.push_back("--help");
    flags.push_back("-h");
    std::string err;
    if (!parse_args(argc, argv, 2, with_value, flags, args, err)) return fail(cmd, kExitUsage, err + "\n" + help);
    if (args.has("--help") || args.has("-h")) {
        std::fputs(help, stdout);
        return kExitOk;
    }
    return kGoOn;
}

bool parse_double(const std::string& s, double& out) {
    if (s.empty()) return false;
    const char* b = s.data();
    const char* e = b + s.size();
    if (*b == '+') ++b;
    auto r = std::from_chars(b, e, out);
    return r.ec == std::errc() && r.ptr == e && std::isfinite(out);
}

bool parse_u32(const std::string& s, uint32_t& out) {
    if (s.empty()) return false;
    auto r = std::from_chars(s.data(), s.data() + s.size(), out);
    return r.ec == std::errc() && r.ptr == s.data() + s.size();
}

bool parse_threads(const Args& args, uint32_t& threads, std::string& err) {
    threads = dffd_platform_cpus();
    if (!args.has("--threads")) return true;
    if (parse_u32(args.get("--threads"), threads) && threads >= 1 && threads <= 256) return true;
    err = "--threads must be an integer in 1..256";
    return false;
}

bool Buffer::reset(size_t bytes) {
    dffd_platform_free(data);
    data = dffd_platform_alloc(bytes);
    size = data ? bytes : 0;
    return data != nullptr;
}

int no_memory(const char* cmd, size_t bytes) {
    return fail(cmd, kExitCapacity, "cannot allocate " + std::to_string(bytes) + " bytes");
}

Buffer::~Buffer() { dffd_platform_free(data); }

double now_seconds() { return dffd_platform_seconds(); }

void append_u32(std::string& s, uint32_t v) {
    char buf[16];
    auto r = std::to_chars(buf, buf + sizeof buf, v);
    s.append(buf, (size_t)(r.ptr - buf));
}

int check_output(const char* cmd, const std::string& option, const std::string& path) {
    if (path.empty()) return fail(cmd, kExitUsage, option + ": empty output path");
    // std::filesystem only answers what kind of file a path is; the writing itself goes through
    // the platform layer.
    namespace fs = std::filesystem;
    std::error_code ec;
    const fs::path p(path);
    if (fs::is_directory(p, ec))
        return fail(cmd, kExitOutput,
                    path + ": cannot write output: is a directory (" + option + " needs a file name)");
    // The output is written to a temporary and renamed over the path: that would replace a
    // device, a pipe or a socket (-o /dev/null) instead of writing to it.
    const fs::file_status st = fs::status(p, ec);
    if (!ec && fs::exists(st) && !fs::is_regular_file(st))
        return fail(cmd, kExitOutput,
                    path + ": cannot write output: not a regular file (a device, pipe or socket, which the "
                           "atomic write, a rename over the path, would replace)");
    const fs::path dir = p.parent_path();
    if (!dir.empty() && !fs::is_directory(dir, ec)) {
        const bool exists = fs::exists(dir, ec);
        return fail(cmd, kExitOutput,
                    path + ": cannot create output: " +
                        (exists ? "'" + dir.string() + "' is not a directory"
                                : "directory '" + dir.string() + "' does not exist"));
    }
    char e[256];
    e[0] = 0;
    dffd_platform_out* probe = dffd_platform_out_open(path.c_str(), e, sizeof e);
    if (!probe) return fail(cmd, kExitOutput, path + ": " + (e[0] ? e : "cannot create output"));
    dffd_platform_out_abort(probe);
    return kExitOk;
}

int check_distinct(const char* cmd, const std::string& option_a, const std::string& a, const std::string& option_b,
                   const std::string& b) {
    std::error_code ec;
    if (a == b || std::filesystem::equivalent(a, b, ec))
        return fail(cmd, kExitUsage, option_a + " and " + option_b + " name the same file, " + a);
    return kExitOk;
}

Outputs::~Outputs() {
    for (const File& f : files_)
        if (!f.done) std::remove(f.staged.c_str());
}

std::string Outputs::stage(const std::string& path) {
    // "out.obj" -> "out.obj.partial.obj": beside the destination (so the rename stays on one file
    // system) and with its extension.
    std::string staged = path + ".partial";
    const size_t slash = path.find_last_of('/'), dot = path.find_last_of('.');
    if (dot != std::string::npos && (slash == std::string::npos || dot > slash + 1)) staged += path.substr(dot);
    files_.push_back({path, staged, false});
    return staged;
}

int Outputs::fail(const std::string& message) const {
    std::string m = message;
    for (const File& f : files_)
        for (size_t at = m.find(f.staged); at != std::string::npos; at = m.find(f.staged, at + f.dest.size()))
            m.replace(at, f.staged.size(), f.dest);
    return dffd_cli::fail(cmd_, kExitOutput, m);
}

int Outputs::commit() {
    std::string written;
    for (File& f : files_) {
        if (std::rename(f.staged.c_str(), f.dest.c_str()) != 0) {
            const int e = errno;
            std::string m = f.dest + ": cannot write output: " + std::strerror(e);
            if (!written.empty()) m += " (" + written + " was written)";
            return dffd_cli::fail(cmd_, kExitOutput, m);
        }
        f.done = true;
        written += (written.empty() ? "" : ", ") + f.dest;
    }
    return kExitOk;
}

std::string describe(const dffd_error& e) {
    const std::string m = e.message, a = std::to_string(e.index), b = std::to_string(e.index2);
    switch (e.item) {
        case DFFD_ITEM_VERTEX:
            return m + (e.item2 == DFFD_ITEM_VERTEX ? " (edge " + a + "-" + b : " (vertex " + a) + ", 0-based)";
        case DFFD_ITEM_TRIANGLE:
            if (e.item2 == DFFD_ITEM_TRIANGLE) return m + " (faces " + a + " and " + b + ", 0-based)";
            if (e.item2 == DFFD_ITEM_VALUE) return m + " (face " + a + ", index " + b + ")";
            return m + " (face " + a + ", 0-based)";
        case DFFD_ITEM_POINT:
            return m + " (point " + a + ", 0-based)";
        case DFFD_ITEM_OFFSET:
            return m + ", at byte " + a;
        case DFFD_ITEM_COUNT:
            return m + (e.item2 == DFFD_ITEM_COUNT ? " (" + a + " against " + b + ")" : " (" + a + ")");
        default:
            return m;
    }
}

int load_binding(const char* cmd, const std::string& path, LoadedBinding& out) {
    dffd_io::FileBytes file;
    std::string err;
    if (!dffd_io::read_file(path, file, err)) return fail(cmd, kExitInput, err);
    const unsigned char* data = file.bytes();
    const size_t size = file.size();
    dffd_binding_limits need;
    dffd_error e;
    dffd_status s = dffd_binding_peek(data, size, &need, &e);
    if (s != DFFD_OK) return fail(cmd, kExitInput, path + ": corrupt binding: " + describe(e));
    if (need.max_entries == 0) need.max_entries = 1;
    // The header's counts agree with the file's size; they may still be ones no binding has
    // (fewer than 4 control points, ...): no size for them.
    const size_t bytes = dffd_binding_size(&need);
    if (bytes == 0) return fail(cmd, kExitInput, path + ": corrupt binding: inconsistent counts in the header");
    out.mem = new Buffer(bytes);
    if (!out.mem->data)
        return fail(cmd, kExitCapacity, path + ": cannot allocate " + std::to_string(bytes) + " bytes for the binding");
    dffd_arena a;
    dffd_arena_init(&a, out.mem->data, out.mem->size);
    s = dffd_binding_init(&out.b, &a, &need);
    if (s != DFFD_OK) return fail(cmd, exit_code_for(s), path + ": binding: " + dffd_status_str(s));
    s = dffd_binding_load(&out.b, data, size, &e);
    if (s != DFFD_OK) return fail(cmd, exit_code_for(s), path + ": corrupt binding: " + describe(e));
    return kExitOk;
}

bool check_coordinate_range(const std::string& path, const std::vector<double>& xyz, std::string& err) {
    for (size_t i = 0; i < xyz.size(); ++i)
        if (!(std::fabs(xyz[i]) <= DFFD_CLOSEST_MAX_COORD)) {
            char buf[64];
            std::snprintf(buf, sizeof buf, "%.17g", xyz[i]);
            err = path + ": vertex " + std::to_string(i / 3) + " has the coordinate " + buf +
                  ", beyond the supported range (magnitude at most 1e64)";
            return false;
        }
    return true;
}

bool parse_write_options(const Args& args, dffd_io::WriteOptions& out, std::string& err) {
    out = dffd_io::WriteOptions();
    if (args.has("--ply-format")) {
        const std::string v = args.get("--ply-format");
        if (v == "ascii")
            out.ply_encoding = dffd_io::WriteOptions::Encoding::Ascii;
        else if (v == "binary")
            out.ply_encoding = dffd_io::WriteOptions::Encoding::Binary;
        else {
            err = "--ply-format must be ascii or binary, not '" + v + "'";
            return false;
        }
    }
    if (args.has("--ply-precision")) {
        const std::string v = args.get("--ply-precision");
        if (v == "float")
            out.ply_precision = dffd_io::WriteOptions::Precision::Float;
        else if (v == "double")
            out.ply_precision = dffd_io::WriteOptions::Precision::Double;
        else {
            err = "--ply-precision must be float or double, not '" + v + "'";
            return false;
        }
    }
    return true;
}

const char* const kWriteOptionsHelp =
    "  --ply-format ascii|binary     a PLY output's encoding (default: the input PLY's when its\n"
    "                                attributes are kept, else binary little-endian)\n"
    "  --ply-precision float|double  a PLY output's x, y, z (and nx, ny, nz) type (default: the\n"
    "                                input PLY's when its attributes are kept, else double)\n";

void note_attributes(const char* cmd, const std::string& model_path, const dffd_io::Mesh& model,
                     const std::string& out_path) {
    const char* f = dffd_io::source_format(model);
    const dffd_io::MeshFormat* of = dffd_io::mesh_format_for(out_path);
    if (f && of && std::string(of->name) != f)
        std::fprintf(stderr, "dffd %s: note: %s's attributes (%s) are kept only in a .%s output; %s gets the geometry\n",
                     cmd, model_path.c_str(), f, f[0] == 'O' ? "obj" : "ply", out_path.c_str());
}

int surface_distances(const char* cmd, const std::string& points_path, const std::vector<double>& points,
                      const std::string& mesh_path, const dffd_io::Mesh& mesh, std::vector<double>& out) {
    std::string err;
    if (!check_coordinate_range(points_path, points, err) || !check_coordinate_range(mesh_path, mesh.xyz, err))
        return fail(cmd, kExitInput, err);
    dffd_closest_limits cl{(uint32_t)mesh.vertex_count(), (uint32_t)mesh.triangle_count()};
    std::vector<unsigned char> mem(dffd_closest_size(&cl) + DFFD_ARENA_ALIGN);
    dffd_arena ar;
    dffd_arena_init(&ar, mem.data(), mem.size());
    dffd_closest c;
    dffd_status st = dffd_closest_init(&c, &ar, &cl);
    if (st == DFFD_OK) st = dffd_closest_build(&c, mesh.xyz.data(), cl.max_vertices, mesh.tri.data(), cl.max_triangles);
    out.assign(points.size() / 3, 0.0);
    uint32_t hint = DFFD_CLOSEST_NONE;
    for (size_t i = 0; st == DFFD_OK && i < out.size(); ++i) {
        dffd_closest_hit h;
        st = dffd_closest_query(&c, &points[3 * i], hint, &h);
        if (st != DFFD_OK) break;
        hint = h.triangle;
        out[i] = std::sqrt(h.dist2);
    }
    if (st != DFFD_OK) return fail(cmd, exit_code_for(st), mesh_path + ": surface distance: " + dffd_status_str(st));
    return kExitOk;
}

bool heat_scale(const Args& args, const std::vector<double>& xyz, double& max, std::string& err) {
    if (args.has("--max")) {
        if (!parse_double(args.get("--max"), max) || !(max > 0) || !std::isfinite(max)) {
            err = "--max must be a finite number > 0";
            return false;
        }
        return true;
    }
    double lo[3] = {0, 0, 0}, hi[3] = {0, 0, 0}, d2 = 0;
    for (size_t i = 0; i < xyz.size(); i += 3)
        for (int k = 0; k < 3; ++k) {
            lo[k] = i ? std::fmin(lo[k], xyz[i + k]) : xyz[i + k];
            hi[k] = i ? std::fmax(hi[k], xyz[i + k]) : xyz[i + k];
        }
    for (int k = 0; k < 3; ++k) d2 += (hi[k] - lo[k]) * (hi[k] - lo[k]);
    max = 0.01 * std::sqrt(d2);
    if (!(max > 0) || !std::isfinite(max)) {
        err = "the default --max (1% of the bounding-box diagonal) is not a positive number: give --max";
        return false;
    }
    return true;
}

void Stats::add(const std::string& key, double v, const char* format) {
    char buf[64];
    if (!std::isfinite(v))
        std::snprintf(buf, sizeof buf, "%s", std::isnan(v) ? "nan" : v > 0 ? "inf" : "-inf");
    else
        std::snprintf(buf, sizeof buf, format, v);
    items_.push_back({key, buf, false});
}

void Stats::add(const std::string& key, uint64_t v) { items_.push_back({key, std::to_string(v), false}); }
void Stats::add_int(const std::string& key, int64_t v) { items_.push_back({key, std::to_string(v), false}); }
void Stats::add_string(const std::string& key, const std::string& v) { items_.push_back({key, v, true}); }

std::string json_escape_text(const std::string& s) {
    std::string o;
    for (char c : s) {
        const unsigned char u = (unsigned char)c;
        if (c == '"' || c == '\\') {
            o += '\\';
            o += c;
        } else if (u < 0x20) {
            char b[8];
            std::snprintf(b, sizeof b, "\\u%04x", u);
            o += b;
        } else {
            o += c;
        }
    }
    return o;
}

std::string Stats::text(bool json) const {
    std::string t;
    if (!json) {
        t = std::string(name_) + ":";
        for (const Item& it : items_) t += " " + it.key + "=" + it.value;
        return t + "\n";
    }
    t = std::string("{\"command\": \"") + name_ + "\"";
    for (const Item& it : items_) {
        t += ", \"" + json_escape_text(it.key) + "\": ";
        if (it.quoted) {
            t += "\"" + json_escape_text(it.value) + "\"";
        } else {
            const bool finite = !(it.value == "nan" || it.value == "inf" || it.value == "-inf");
            t += finite ? it.value : "null";
        }
    }
    return t + "}\n";
}

void Stats::print(bool json, FILE* kv_stream) const {
    const std::string t = text(json);
    std::fwrite(t.data(), 1, t.size(), json ? stdout : kv_stream);
    std::fflush(json ? stdout : kv_stream);
}

void StatsLine::printf(const char* format, ...) {
    char buf[2048];
    va_list ap;
    va_start(ap, format);
    const int n = std::vsnprintf(buf, sizeof buf, format, ap);
    va_end(ap);
    if (n > 0) s_.append(buf, (size_t)n < sizeof buf ? (size_t)n : sizeof buf - 1);
}

void StatsLine::end() {
    if (!s_.empty() && s_.back() == '\n') s_.pop_back();
    const std::string out = json_ ? kv_line_to_json(s_) : s_ + "\n";
    FILE* f = json_ ? stream_ : stderr;
    std::fwrite(out.data(), 1, out.size(), f);
    std::fflush(f);
    s_.clear();
}

namespace {
// A JSON number as RFC 8259 has it: -? (0 | [1-9][0-9]*) (. [0-9]+)? ([eE] [+-]? [0-9]+)?
bool json_number(const std::string& v) {
    size_t i = 0;
    const size_t n = v.size();
    if (i < n && v[i] == '-') ++i;
    if (i >= n) return false;
    if (v[i] == '0') {
        ++i;
    } else if (v[i] >= '1' && v[i] <= '9') {
        while (i < n && std::isdigit((unsigned char)v[i])) ++i;
    } else {
        return false;
    }
    if (i < n && v[i] == '.') {
        ++i;
        const size_t d = i;
        while (i < n && std::isdigit((unsigned char)v[i])) ++i;
        if (i == d) return false;
    }
    if (i < n && (v[i] == 'e' || v[i] == 'E')) {
        ++i;
        if (i < n && (v[i] == '+' || v[i] == '-')) ++i;
        const size_t d = i;
        while (i < n && std::isdigit((unsigned char)v[i])) ++i;
        if (i == d) return false;
    }
    return i == n;
}
}  // namespace

std::string kv_line_to_json(const std::string& line) {
    const size_t colon = line.find(':');
    std::string j = "{\"command\": \"" + json_escape_text(line.substr(0, colon)) + "\"";
    size_t p = colon == std::string::npos ? line.size() : colon + 1;
    while (p < line.size()) {
        while (p < line.size() && line[p] == ' ') ++p;
        const size_t e = line.find(' ', p);
        const std::string tok = line.substr(p, e == std::string::npos ? std::string::npos : e - p);
        p = e == std::string::npos ? line.size() : e;
        if (tok.empty()) continue;
        const size_t eq = tok.find('=');
        const std::string k = tok.substr(0, eq), v = eq == std::string::npos ? "" : tok.substr(eq + 1);
        j += ", \"" + json_escape_text(k) + "\": ";
        if (json_number(v))
            j += v;
        else if (v == "nan" || v == "-nan" || v == "inf" || v == "-inf")
            j += "null";
        else
            j += "\"" + json_escape_text(v) + "\"";
    }
    return j + "}\n";
}

}  // namespace dffd_cli
