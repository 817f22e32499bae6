// dffd_io meshes (dffd/io/mesh.h): the table of mesh formats, reading and writing by name or
// content, and what the formats share (mesh_format.h).
#include <cmath>
#include <limits>

#include "dffd/io/file.h"
#include "mesh_format.h"
#include "source.h"

namespace dffd_io {

// The mesh formats, in the order their sniffers are tried. A new format: its file
// (src/io/<format>.cpp, defining its MeshFormat) and its entry here.
extern const MeshFormat kXyzFormat, kObjFormat, kOffFormat, kPlyFormat;

namespace {

const MeshFormat* const kTable[] = {&kXyzFormat, &kObjFormat, &kOffFormat, &kPlyFormat};
constexpr size_t kCount = sizeof kTable / sizeof kTable[0];

using text::Where;

std::string lower_ext(const std::string& path) {
    const size_t slash = path.find_last_of("/\\");
    const size_t dot = path.find_last_of('.');
    if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) return "";
    if (dot == (slash == std::string::npos ? 0 : slash + 1)) return "";  // ".obj" is a hidden file
    std::string e = path.substr(dot + 1);
    for (char& c : e)
        if (c >= 'A' && c <= 'Z') c = static_cast<char>(c - 'A' + 'a');
    return e;
}

// "A, B or C": the names (or ".ext" for `dotted`) of the formats that pass `keep`.
template <class Keep>
std::string listed(Keep keep, bool dotted) {
    std::vector<std::string> names;
    for (const MeshFormat* f : kTable)
        if (keep(*f)) names.push_back(dotted ? std::string(".") + f->extensions[0] : f->name);
    std::string s;
    for (size_t i = 0; i < names.size(); ++i)
        s += (i == 0 ? "" : i + 1 == names.size() ? " or " : ", ") + names[i];
    return s;
}

// The file at path, its format (by name, else by content) and the parse; `faces` refuses a point
// format before it is parsed.
bool read_any(const std::string& path, bool faces, const ReadOptions& options, Mesh& out, std::string& err) {
    out = Mesh();
    FileBytes f;
    if (!read_file(path, f, err)) return false;
    const MeshFormat* fmt = mesh_format_for(path);
    if (!fmt) fmt = sniff_mesh_format(f.chars(), f.size());
    if (!fmt) {
        err = text::message(path, Where::file(),
                            "unknown format (extension not recognised and the content is not " +
                                listed([](const MeshFormat&) { return true; }, false) + ")");
        return false;
    }
    if (faces && !fmt->faces) {
        err = text::message(path, Where::file(),
                            std::string("a point file (") + fmt->name + ") has no faces; a mesh must be " +
                                listed([](const MeshFormat& m) { return m.faces; }, false));
        return false;
    }
    return parse_mesh(*fmt, f.chars(), f.size(), path, options, out, err);
}

}  // namespace

namespace mesh {

bool text_end(const text::Lines& lines, const text::Report& report, const Mesh& m) {
    if (lines.bad()) return false;
    if (m.xyz.empty()) return report.line(lines.line() ? lines.line() : 1, "no vertices");
    return true;
}

std::string coord_problem(text::Num r, const text::Tok& t) {
    if (r == text::Num::NonFinite) return "non-finite coordinate " + t.q();
    if (r == text::Num::Overflow) return "coordinate " + t.q() + " out of range (overflows a double)";
    return "bad number " + t.q();
}

bool text_body(const char* d, size_t n, const text::Report& report, const char*& body) {
    const size_t bom = text::bom_size(d, n);
    body = d + bom;
    if (n == bom) return report.line(1, "empty file");
    return true;
}

bool first_token(const char* d, size_t n, text::Tok& t) {
    text::Lines lines(d + text::bom_size(d, n), d + n);
    const char *b = nullptr, *e = nullptr;
    return lines.next_content(b, e) && text::next_tok(b, e, t);
}

bool check_writable(const std::string& path, const Mesh& m, std::string& err) {
    auto refuse = [&](const std::string& why) {
        err = text::message(path, Where::file(), "refusing to write: " + why);
        return false;
    };
    using text::num;
    if (m.xyz.size() % 3 != 0)
        return refuse("coordinate array length " + num(m.xyz.size()) + " is not a multiple of 3");
    if (m.tri.size() % 3 != 0) return refuse("index array length " + num(m.tri.size()) + " is not a multiple of 3");
    const size_t nv = m.vertex_count();
    if (nv == 0) return refuse("mesh has no vertices");
    if (nv > std::numeric_limits<uint32_t>::max()) return refuse("too many vertices");
    for (size_t i = 0; i < m.xyz.size(); ++i)
        if (!std::isfinite(m.xyz[i])) return refuse("vertex " + num(i / 3) + " has a non-finite coordinate");
    for (size_t i = 0; i < m.tri.size(); ++i)
        if (m.tri[i] >= nv)
            return refuse("triangle " + num(i / 3) + " refers to vertex " + num(m.tri[i]) + ", but the mesh has " +
                          num(nv) + " vertices");
    const size_t nc = m.attributes.rgb.size();
    if (nc != 0 && nc != 3 * nv)
        return refuse(num(nc) + " colour bytes for " + num(nv) + " vertices (3 per vertex)");
    return true;
}

}  // namespace mesh

const MeshFormat* const* mesh_formats(size_t& count) {
    count = kCount;
    return kTable;
}

const MeshFormat* mesh_format_for(const std::string& path) {
    const std::string e = lower_ext(path);
    if (e.empty()) return nullptr;
    for (const MeshFormat* f : kTable)
        for (const char* const* x = f->extensions; *x; ++x)
            if (e == *x) return f;
    return nullptr;
}

const MeshFormat* sniff_mesh_format(const char* data, size_t size) {
    for (const MeshFormat* f : kTable)
        if (f->sniff && f->sniff(data ? data : "", data ? size : 0)) return f;
    return nullptr;
}

bool can_write_mesh(const std::string& path) {
    const MeshFormat* f = mesh_format_for(path);
    return f && f->write;
}

bool parse_mesh(const MeshFormat& format, const char* data, size_t size, const std::string& name,
                const ReadOptions& options, Mesh& out, std::string& err) {
    return text::parse_with(
        [&](const char* d, size_t n, const text::Report& report, Mesh& fresh) {
            return format.parse(d, n, report.name, options, fresh, report.err);
        },
        data, size, name, out, err);
}

bool read_mesh(const std::string& path, Mesh& out, std::string& err, const ReadOptions& options) {
    if (!read_any(path, true, options, out, err)) return false;
    if (out.tri.empty()) {
        out = Mesh();
        err = text::message(path, Where::file(), "no faces (a mesh needs at least one triangle)");
        return false;
    }
    return true;
}

bool read_points(const std::string& path, Mesh& out, std::string& err, const ReadOptions& options) {
    if (!read_any(path, false, options, out, err)) return false;
    out.tri.clear();
    out.tri.shrink_to_fit();
    return true;
}

bool write_mesh(const std::string& path, const Mesh& m, std::string& err) {
    return write_mesh(path, m, WriteOptions(), err);
}

const char* source_format(const Mesh& m) {
    const MeshSource* s = m.attributes.source.get();
    if (!s) return nullptr;
    return s->kind == MeshSource::Kind::Obj ? "OBJ" : "PLY";
}

bool write_mesh(const std::string& path, const Mesh& m, const WriteOptions& options, std::string& err) {
    const MeshFormat* f = mesh_format_for(path);
    if (!f || !f->write) {
        err = text::message(path, Where::file(),
                            "cannot write this format (use " +
                                listed([](const MeshFormat& x) { return x.write != nullptr; }, true) + ")");
        return false;
    }
    if (f == &kPlyFormat) return write_ply(path, m, options, err);
    return f->write(path, m, err);
}

}  // namespace dffd_io
