// libFuzzer target: the PLY reader, geometry and vertex colours (dffd_io::parse_mesh with and
// without ReadOptions::vertex_colors, as `dffd render --colors` reads a mesh).
//
// Each input is parsed as it is, twice: without the colours and with them. Both must satisfy
// the invariants of fuzz_mesh.h, and:
//   - asking for the colours adds only the colour checks: a parse with them that succeeds has
//     the geometry of the parse without them, bit for bit, and colours either absent or one per
//     vertex; a parse with them that fails where the parse without them succeeded names a
//     colour ("colour", "is a list");
//   - a mesh the reader accepted, written by write_ply in binary and in ascii (with its colours),
//     reads back to the same bits.
// Then the input drives a generator of a valid PLY file (dffd/io/mesh.h): ascii, binary little-
// or big-endian; x, y, z of any of the 8 types (names and aliases), in any order among other
// scalar and list properties; the face list vertex_indices or vertex_index of any integer count
// and index types, fan-triangulated; other elements, before, between or after, of any count
// (0 too); comment and obj_info lines; red, green, blue of any type with the documented
// scaling; a BOM, CRLF. Both parses must accept it and give back exactly its mesh; the colours
// (all three present: the bytes; uchar as they are, other integer types 0..255 as they are,
// ushort v to v / 257 and float c to 255 c clamped to [0, 1], each rounded to within 1/2).
#include <algorithm>
#include <cmath>

#include "fuzz_mesh.h"

namespace {

const dffd_io::ReadOptions kPlain;
const dffd_io::ReadOptions kColours = [] {
    dffd_io::ReadOptions o;
    o.vertex_colors = true;
    return o;
}();

bool parse(const char* d, size_t n, const std::string& name, const dffd_io::ReadOptions& options, dffd_io::Mesh& m,
           std::string& err) {
    return dffd_io::parse_mesh(fuzz::format_named("x.ply"), d, n, name, options, m, err);
}

bool write_binary(const std::string& path, const dffd_io::Mesh& m, std::string& err) {
    return dffd_io::write_ply(path, m, false, err);
}
bool write_ascii(const std::string& path, const dffd_io::Mesh& m, std::string& err) {
    return dffd_io::write_ply(path, m, true, err);
}

// ---------------------------------------------------------------------------------------------
// The generator. The PLY types, as the format defines them (the harness's own table).

enum Type { I8, U8, I16, U16, I32, U32, F32, F64 };
struct TypeDef {
    const char* name;
    const char* alias;
    int size;
    bool integer;
    long long lo, hi;
};
const TypeDef kType[] = {{"char", "int8", 1, true, -128, 127},
                         {"uchar", "uint8", 1, true, 0, 255},
                         {"short", "int16", 2, true, -32768, 32767},
                         {"ushort", "uint16", 2, true, 0, 65535},
                         {"int", "int32", 4, true, INT32_MIN, INT32_MAX},
                         {"uint", "uint32", 4, true, 0, UINT32_MAX},
                         {"float", "float32", 4, false, 0, 0},
                         {"double", "float64", 8, false, 0, 0}};

enum Role { Other, AxisX, AxisY, AxisZ, Red, Green, Blue, Indices };

struct Prop {
    std::string name;
    bool list = false;
    Type type = F32, count = U8;
    Role role = Other;
};

struct Elem {
    std::string name;
    uint32_t count = 0;
    std::vector<Prop> props;
    bool vertex = false, face = false;
};

enum Format { Ascii, LE, BE };

// The file being written: the header's lines, then the body as text or bytes.
struct Out {
    Format format;
    fuzz::TextWriter* text;  // the ascii body's lines
    std::string bytes;       // the binary body
    std::string line;        // the ascii line being built
};

Type pick_type(fuzz::Choices& c) { return static_cast<Type>(c.below(8)); }

// An integer type that holds 0..max.
Type index_type(fuzz::Choices& c, uint64_t max) {
    for (int tries = 0; tries < 4; ++tries) {
        const Type t = static_cast<Type>(c.below(6));
        if (static_cast<uint64_t>(kType[t].hi) >= max) return t;
    }
    return U32;
}

std::string type_name(fuzz::Choices& c, Type t) { return c.one_in(3) ? kType[t].alias : kType[t].name; }

void put_binary(Out& o, Type t, uint64_t bits) {
    const int n = kType[t].size;
    for (int i = 0; i < n; ++i) {
        const int shift = 8 * (o.format == BE ? n - 1 - i : i);
        o.bytes += static_cast<char>((bits >> shift) & 0xFF);
    }
}

// A real v of type t (F32 or F64) in binary: its bits, as a float for F32. Returns the value
// the file holds (v rounded to float for F32).
double put_real_binary(Out& o, Type t, double v) {
    if (t == F32) {
        const float f = static_cast<float>(v);
        uint32_t u;
        std::memcpy(&u, &f, 4);
        put_binary(o, t, u);
        return static_cast<double>(f);
    }
    uint64_t u;
    std::memcpy(&u, &v, 8);
    put_binary(o, t, u);
    return v;
}

void put_token(Out& o, fuzz::Choices& c, const std::string& tok) {
    if (!o.line.empty()) o.line += fuzz::sep(c);
    o.line += tok;
}

// An integer value v of type t.
void put_int(Out& o, fuzz::Choices& c, Type t, long long v) {
    if (o.format == Ascii)
        put_token(o, c, fuzz::int_token(c, v));
    else
        put_binary(o, t, static_cast<uint64_t>(v));
}

// A real of a float type: its value as the reader sees it (a float widened to double).
double put_real(Out& o, fuzz::Choices& c, Type t, bool coordinate) {
    if (o.format == Ascii) {
        if (!coordinate && c.one_in(12)) {  // a skipped property may hold anything a number can
            static const char* const odd[] = {"nan", "inf", "-inf", "1e999", "-1e999"};
            put_token(o, c, odd[c.below(5)]);
            return NAN;
        }
        const fuzz::Real r = fuzz::real(c, t == F32);
        put_token(o, c, r.tok);
        return r.value;
    }
    double v;
    if (coordinate || c.one_in(2)) {
        v = fuzz::real(c, t == F32).value;
    } else {  // any bits: NaN, infinities, subnormals
        v = fuzz::any_double(c);
        if (c.one_in(4)) v = c.one_in(2) ? NAN : -INFINITY;
        if (t == F32) v = static_cast<double>(static_cast<float>(v));
    }
    put_real_binary(o, t, v);
    return v;
}

// A colour value of type t: returns the exact value on the 0..255 scale that the reader's byte
// must be within 1/2 of (float types: 1/2 + 1e-4, as a float property in ascii may be read as the
// token's double or as its float).
double put_colour(Out& o, fuzz::Choices& c, Type t) {
    if (kType[t].integer) {
        const long long v = t == U16 ? c.range(0, 65535) : c.range(0, std::min<long long>(255, kType[t].hi));
        put_int(o, c, t, v);
        return t == U16 ? static_cast<double>(v) / 257.0 : static_cast<double>(v);
    }
    double v;
    if (o.format == Ascii && c.one_in(10)) {
        const bool neg = c.one_in(2);
        put_token(o, c, neg ? "-1e999" : "1e999");  // overflows: clamped
        return neg ? 0.0 : 255.0;
    }
    if (o.format != Ascii && c.one_in(10)) {
        v = c.one_in(2) ? INFINITY : -INFINITY;
        put_real_binary(o, t, v);
    } else {
        const double raw = c.one_in(4) ? fuzz::real(c, t == F32).value : static_cast<double>(c.range(-64, 320)) / 256.0;
        if (o.format == Ascii) {
            const std::string tok = fuzz::fmt("%.17g", raw);
            put_token(o, c, tok);
            v = fuzz::strtod_value(tok);
            if (t == F32) v = static_cast<double>(static_cast<float>(v));
        } else {
            v = put_real_binary(o, t, raw);
        }
    }
    return 255.0 * (v < 0 ? 0.0 : v > 1 ? 1.0 : v);
}

// A scalar of type t for a property of no interest to the reader.
void put_other(Out& o, fuzz::Choices& c, Type t) {
    if (kType[t].integer)
        put_int(o, c, t, c.range(kType[t].lo, kType[t].hi));
    else
        put_real(o, c, t, false);
}

const char* const kVertexExtras[] = {"nx", "ny", "nz", "confidence", "intensity", "alpha", "u", "v", "quality", "s"};
const char* const kFaceExtras[] = {"flags", "red", "green", "blue", "material_index", "quality"};
const char* const kOtherElements[] = {"edge", "material", "camera", "range_grid", "tristrips"};

// Adds a property with a name not yet used in the element.
void add_prop(Elem& e, const Prop& p) {
    for (const Prop& q : e.props)
        if (q.name == p.name) return;
    e.props.push_back(p);
}

void shuffle(fuzz::Choices& c, std::vector<Prop>& v) {
    for (size_t i = v.size(); i > 1; --i) std::swap(v[i - 1], v[c.below(static_cast<uint32_t>(i))]);
}

struct Plan {
    std::vector<Elem> elems;
    bool colours = false;  // red, green and blue all in the vertex element
};

Plan plan(fuzz::Choices& c) {
    Plan p;
    Elem v;
    v.name = "vertex";
    v.vertex = true;
    v.count = 1 + c.below(16);
    {
        static const char* const axes[] = {"x", "y", "z"};
        for (int a = 0; a < 3; ++a) {
            Prop q;
            q.name = axes[a];
            q.type = c.one_in(3) ? pick_type(c) : (c.one_in(2) ? F32 : F64);
            q.role = static_cast<Role>(AxisX + a);
            v.props.push_back(q);
        }
    }
    const uint32_t colours = c.below(4);  // 0: none, 1: some (no colours then), 2, 3: all three
    static const char* const rgb[] = {"red", "green", "blue"};
    for (int k = 0; k < 3; ++k) {
        if (colours == 0 || (colours == 1 && k == 2)) continue;
        Prop q;
        q.name = rgb[k];
        q.type = c.one_in(2) ? U8 : pick_type(c);
        q.role = static_cast<Role>(Red + k);
        v.props.push_back(q);
    }
    p.colours = colours >= 2;
    for (uint32_t k = c.below(5) == 4 ? 1 + c.below(3) : 0; k-- > 0;) {
        Prop q;
        q.name = kVertexExtras[c.below(10)];
        q.type = pick_type(c);
        q.list = c.one_in(5);
        if (q.list) q.count = static_cast<Type>(c.below(6));
        add_prop(v, q);
    }
    shuffle(c, v.props);
    p.elems.push_back(v);
    if (c.below(5) != 0) {
        Elem f;
        f.name = "face";
        f.face = true;
        f.count = c.below(12);
        Prop q;
        q.name = c.one_in(4) ? "vertex_index" : "vertex_indices";
        q.list = true;
        q.count = static_cast<Type>(c.below(6));
        q.type = index_type(c, v.count - 1);
        q.role = Indices;
        f.props.push_back(q);
        for (uint32_t k = c.one_in(4) ? 1 + c.below(3) : 0; k-- > 0;) {
            Prop e;
            e.name = kFaceExtras[c.below(6)];
            e.type = pick_type(c);
            e.list = c.one_in(4);
            if (e.list) e.count = static_cast<Type>(c.below(6));
            add_prop(f, e);
        }
        shuffle(c, f.props);
        p.elems.push_back(f);
    }
    for (uint32_t k = c.one_in(4) ? 1 + c.below(2) : 0; k-- > 0;) {
        Elem e;
        e.name = kOtherElements[c.below(5)];
        bool taken = false;
        for (const Elem& x : p.elems) taken = taken || x.name == e.name;
        if (taken) continue;
        e.count = c.below(4);
        for (uint32_t j = 1 + c.below(3); j-- > 0;) {
            Prop q;
            q.name = std::string("p") + static_cast<char>('a' + c.below(6));
            q.type = pick_type(c);
            q.list = c.one_in(3);
            if (q.list) q.count = static_cast<Type>(c.below(6));
            add_prop(e, q);
        }
        p.elems.push_back(e);
    }
    // Elements in any order.
    for (size_t i = p.elems.size(); i > 1; --i) std::swap(p.elems[i - 1], p.elems[c.below(static_cast<uint32_t>(i))]);
    return p;
}

struct Want {
    dffd_io::Mesh mesh;
    std::vector<double> colour;  // 3 per vertex, on the 0..255 scale: the byte within 1/2
};

// One element instance.
void instance(Out& o, fuzz::Choices& c, const Elem& e, uint32_t nv, Want& want) {
    double xyz[3] = {0, 0, 0}, rgb[3] = {0, 0, 0};
    for (const Prop& p : e.props) {
        if (p.list) {
            if (p.role == Indices) {
                const uint32_t k = 3 + (c.one_in(3) ? c.below(4) : 0);
                put_int(o, c, p.count, k);
                std::vector<uint32_t> corners;
                for (uint32_t j = 0; j < k; ++j) {
                    corners.push_back(c.below(nv));
                    put_int(o, c, p.type, corners.back());
                }
                fuzz::fan(corners, want.mesh.tri);
            } else {
                const uint32_t k = c.below(4);
                put_int(o, c, p.count, k);
                for (uint32_t j = 0; j < k; ++j) put_other(o, c, p.type);
            }
            continue;
        }
        if (p.role >= AxisX && p.role <= AxisZ && e.vertex) {
            double v;
            if (kType[p.type].integer) {
                const long long i = c.range(kType[p.type].lo, kType[p.type].hi);
                put_int(o, c, p.type, i);
                v = static_cast<double>(i);
            } else {
                v = put_real(o, c, p.type, true);
            }
            xyz[p.role - AxisX] = v;
        } else if (p.role >= Red && p.role <= Blue && e.vertex) {
            rgb[p.role - Red] = put_colour(o, c, p.type);
        } else {
            put_other(o, c, p.type);
        }
    }
    if (e.vertex) {
        want.mesh.xyz.insert(want.mesh.xyz.end(), xyz, xyz + 3);
        want.colour.insert(want.colour.end(), rgb, rgb + 3);
    }
    if (o.format == Ascii) {
        o.text->line(o.line);
        o.line.clear();
    }
}

struct GeneratedPly {
    std::string file;
    Want want;
    bool colours;
};

GeneratedPly generate(fuzz::Choices& c) {
    GeneratedPly g;
    const Plan p = plan(c);
    g.colours = p.colours;
    const fuzz::TextStyle style = fuzz::text_style(c, false);
    fuzz::TextWriter head(style);
    static const char* const kFormats[] = {"ascii", "binary_little_endian", "binary_big_endian"};
    const Format format = static_cast<Format>(c.below(3));
    auto extra_lines = [&] {
        while (c.one_in(5))
            head.line(c.one_in(3) ? "obj_info" + fuzz::sep(c) + "generated by fuzz_ply"
                                  : "comment" + (c.one_in(4) ? std::string() : fuzz::sep(c) + "made" + fuzz::comment_text(c)));
    };
    head.line("ply");
    extra_lines();
    head.line("format" + fuzz::sep(c) + kFormats[format] + fuzz::sep(c) + "1.0");
    extra_lines();
    uint32_t nv = 0;
    for (const Elem& e : p.elems) {
        if (e.vertex) nv = e.count;
        head.line("element" + fuzz::sep(c) + e.name + fuzz::sep(c) + fuzz::int_token(c, e.count));
        for (const Prop& q : e.props) {
            head.line("property" + fuzz::sep(c) +
                      (q.list ? "list" + fuzz::sep(c) + type_name(c, q.count) + fuzz::sep(c) : std::string()) +
                      type_name(c, q.type) + fuzz::sep(c) + q.name);
            extra_lines();
        }
    }
    head.line("end_header");
    std::string file = head.finish();
    if (!style.last_newline) file += style.crlf ? "\r\n" : "\n";  // the header's last line always ends
    fuzz::TextStyle body_style = style;
    body_style.bom = false;
    fuzz::TextWriter body(body_style);
    Out o{format, &body, std::string(), std::string()};
    for (const Elem& e : p.elems)
        for (uint32_t i = 0; i < e.count; ++i) instance(o, c, e, nv, g.want);
    g.file = file + (format == Ascii ? body.finish() : o.bytes);
    return g;
}

void check_generated(fuzz::Choices& c) {
    const GeneratedPly g = generate(c);
    const fuzz::Exact bytes(g.file);
    for (int with = 0; with < 2; ++with) {
        dffd_io::Mesh m;
        std::string err;
        if (!fuzz::parse_checked(parse, bytes.data(), bytes.size(), "generated", with ? kColours : kPlain, m, err)) {
            fuzz::show_false_failure(g.file, err);
            FUZZ_FAIL("false failure: a valid PLY file refused");
        }
        FUZZ_CHECK(fuzz::same_bits(m.xyz, g.want.mesh.xyz));
        FUZZ_CHECK(m.tri == g.want.mesh.tri);
        if (!with || !g.colours) {
            FUZZ_CHECK(m.attributes.rgb.empty());
            continue;
        }
        FUZZ_CHECK(m.attributes.rgb.size() == g.want.colour.size());
        for (size_t i = 0; i < g.want.colour.size(); ++i)
            FUZZ_CHECK(std::fabs(m.attributes.rgb[i] - g.want.colour[i]) <= 0.5 + 1e-4);
    }
}

bool names_colour(const std::string& err) {
    return err.find("colour") != std::string::npos || err.find("is a list") != std::string::npos;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    const char* d = reinterpret_cast<const char*>(data);
    dffd_io::Mesh plain, coloured;
    std::string err_plain, err_coloured;
    const bool ok_plain = fuzz::parse_checked(parse, d, size, "fuzz", kPlain, plain, err_plain);
    const bool ok_coloured = fuzz::parse_checked(parse, d, size, "fuzz", kColours, coloured, err_coloured);
    FUZZ_CHECK(plain.attributes.rgb.empty());
    if (ok_coloured) {
        FUZZ_CHECK(ok_plain);
        FUZZ_CHECK(fuzz::same_bits(coloured.xyz, plain.xyz) && coloured.tri == plain.tri);
    } else if (ok_plain) {
        if (!names_colour(err_coloured)) std::fprintf(stderr, "fuzz: %s\n", err_coloured.c_str());
        FUZZ_CHECK(names_colour(err_coloured));
    }
    if (ok_coloured) {
        fuzz::check_written(coloured, "/rt.ply", write_binary, parse, kColours);
        fuzz::check_written(coloured, "/rt_ascii.ply", write_ascii, parse, kColours);
    } else if (ok_plain) {
        fuzz::check_written(plain, "/rt.ply", write_binary, parse, kPlain);
    }
    // With the attributes kept: written in the file's own encoding and types by default.
    fuzz::check_kept_source(parse, d, size, ok_plain, plain, ".ply",
                            [](const std::string& path, const dffd_io::Mesh& m, std::string& err) {
                                return dffd_io::write_mesh(path, m, err);
                            });
    fuzz::Choices c(data, size);
    check_generated(c);
    return 0;
}
