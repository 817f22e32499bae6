// Mesh formats (dffd/io/mesh.h, src/io): readers on valid input, the broken corpus, writers and round trips,
// bounded allocation for absurd header counts, the bundled real meshes.
#include <doctest/doctest.h>

#include <algorithm>
#include <atomic>
#include <charconv>
#include <clocale>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <new>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <unistd.h>

#include "dffd/io/displacements.h"
#include "dffd/io/file.h"
#include "dffd/io/image_list.h"
#include "dffd/io/mesh.h"
#include "dffd/platform.h"

// ---------------------------------------------------------------------------------------------
// Allocation watch: the largest single operator-new request while g_watch is on. Used to prove
// that an absurd header count never turns into a giant reservation (a vector reserve is one
// allocation of the whole size).
namespace {
std::atomic<bool> g_watch{false};
std::atomic<size_t> g_largest{0};
}  // namespace

// Out of line, so the compiler does not pair the inlined free() with operator new and warn.
__attribute__((noinline)) void* watched_malloc(std::size_t n) {
    if (g_watch.load(std::memory_order_relaxed)) {
        size_t cur = g_largest.load(std::memory_order_relaxed);
        while (n > cur && !g_largest.compare_exchange_weak(cur, n)) {
        }
    }
    return std::malloc(n ? n : 1);
}
__attribute__((noinline)) void watched_free(void* p) noexcept { std::free(p); }

void* operator new(std::size_t n) {
    if (void* p = watched_malloc(n)) return p;
    throw std::bad_alloc();
}
void* operator new[](std::size_t n) {
    if (void* p = watched_malloc(n)) return p;
    throw std::bad_alloc();
}
void* operator new(std::size_t n, const std::nothrow_t&) noexcept { return watched_malloc(n); }
void* operator new[](std::size_t n, const std::nothrow_t&) noexcept { return watched_malloc(n); }
void operator delete(void* p, const std::nothrow_t&) noexcept { watched_free(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { watched_free(p); }
void operator delete(void* p) noexcept { watched_free(p); }
void operator delete[](void* p) noexcept { watched_free(p); }
void operator delete(void* p, std::size_t) noexcept { watched_free(p); }
void operator delete[](void* p, std::size_t) noexcept { watched_free(p); }

namespace fs = std::filesystem;
using dffd_io::Mesh;

namespace {

const std::string kIoDir = std::string(DFFD_TEST_DATA_DIR) + "/io";

bool contains(const std::string& s, const std::string& sub) {
    return s.find(sub) != std::string::npos;
}
bool starts_with(const std::string& s, const std::string& pre) {
    return s.size() >= pre.size() && s.compare(0, pre.size(), pre) == 0;
}

std::string slurp(const std::string& path) {
    std::ifstream f(path, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
}

using ParseFn = bool (*)(const char*, size_t, const std::string&, Mesh&, std::string&);

// The format's name for a file name ("" when the extension names none).
std::string format_of(const std::string& path) {
    const dffd_io::MeshFormat* f = dffd_io::mesh_format_for(path);
    return f ? f->name : "";
}

// The public parser of the format a file name names.
ParseFn parser_for(const std::string& path) {
    const std::string f = format_of(path);
    if (f == "xyz") return dffd_io::parse_xyz;
    if (f == "OBJ") return dffd_io::parse_obj;
    if (f == "OFF") return dffd_io::parse_off;
    if (f == "PLY") return dffd_io::parse_ply;
    return nullptr;
}

// Parses `text` with `fn`; on failure prints the message (so a failing CHECK shows why).
Mesh parse_ok(ParseFn fn, const std::string& text, const std::string& name = "t") {
    Mesh m;
    std::string err;
    bool ok = fn(text.data(), text.size(), name, m, err);
    INFO("message: " << err);
    CHECK(ok);
    CHECK(err.empty());
    return m;
}

// Expects failure: returns the message; checks the output is empty.
std::string parse_fail(ParseFn fn, const std::string& text, const std::string& name = "t") {
    Mesh m;
    m.xyz = {1, 2, 3};  // must be cleared
    m.tri = {0, 0, 0};
    std::string err;
    bool ok = fn(text.data(), text.size(), name, m, err);
    CHECK_FALSE(ok);
    CHECK(m.xyz.empty());
    CHECK(m.tri.empty());
    CHECK(starts_with(err, name + ":"));
    return err;
}

std::string bom_crlf(const std::string& s) {
    std::string out = "\xEF\xBB\xBF";
    for (char c : s) {
        if (c == '\n') out += '\r';
        out += c;
    }
    return out;
}

bool same_bits(const std::vector<double>& a, const std::vector<double>& b) {
    return a.size() == b.size() &&
           (a.empty() || std::memcmp(a.data(), b.data(), a.size() * 8) == 0);
}

// A scratch directory, removed at the end of the test.
struct TempDir {
    fs::path dir;
    TempDir() {
        static int serial = 0;
        dir = fs::temp_directory_path() /
              ("dffd_test_io_" + std::to_string(getpid()) + "_" + std::to_string(serial++));
        fs::create_directories(dir);
    }
    ~TempDir() {
        std::error_code ec;
        fs::remove_all(dir, ec);
    }
    std::string path(const std::string& name) const { return (dir / name).string(); }
    std::vector<std::string> entries() const {
        std::vector<std::string> v;
        for (const auto& e : fs::directory_iterator(dir)) v.push_back(e.path().filename().string());
        std::sort(v.begin(), v.end());
        return v;
    }
};

// ---------------------------------------------------------------------------------------------
// A small PLY writer for the tests (independent of the library's writer): any scalar type, lists,
// ascii / little / big endian.
enum class Enc { Ascii, LE, BE };

struct TypeInfo {
    const char* name;
    int size;
    bool is_float;
    bool is_signed;
};
const TypeInfo kTypes[] = {
    {"char", 1, false, true},    {"int8", 1, false, true},    {"uchar", 1, false, false},
    {"uint8", 1, false, false},  {"short", 2, false, true},   {"int16", 2, false, true},
    {"ushort", 2, false, false}, {"uint16", 2, false, false}, {"int", 4, false, true},
    {"int32", 4, false, true},   {"uint", 4, false, false},   {"uint32", 4, false, false},
    {"float", 4, true, true},    {"float32", 4, true, true},  {"double", 8, true, true},
    {"float64", 8, true, true}};

const TypeInfo& type_info(const std::string& name) {
    for (const TypeInfo& t : kTypes)
        if (name == t.name) return t;
    FAIL("unknown test type " << name);
    return kTypes[0];
}

void put_value(std::string& out, const std::string& type, double v, Enc enc) {
    const TypeInfo& t = type_info(type);
    if (enc == Enc::Ascii) {
        if (!out.empty() && out.back() != '\n') out += ' ';
        char buf[64];
        char* e;
        if (t.is_float)
            e = std::to_chars(buf, buf + 64,
                              t.size == 4 ? static_cast<double>(static_cast<float>(v)) : v)
                    .ptr;
        else
            e = std::to_chars(buf, buf + 64, static_cast<long long>(v)).ptr;
        out.append(buf, e);
        return;
    }
    uint64_t u;
    if (t.is_float && t.size == 4) {
        float f = static_cast<float>(v);
        uint32_t w;
        std::memcpy(&w, &f, 4);
        u = w;
    } else if (t.is_float) {
        std::memcpy(&u, &v, 8);
    } else {
        u = static_cast<uint64_t>(static_cast<long long>(v));
    }
    for (int i = 0; i < t.size; ++i) {
        int shift = enc == Enc::LE ? 8 * i : 8 * (t.size - 1 - i);
        out += static_cast<char>(static_cast<unsigned char>((u >> shift) & 0xFF));
    }
}

struct TProp {
    std::string type, name, count_type;  // count_type non-empty: a list
};
struct TElem {
    std::string name;
    std::vector<TProp> props;
    std::vector<std::vector<double>> rows;  // list properties: count, then the items
};

std::string make_ply(Enc enc, const std::vector<TElem>& els, const std::string& extra_header = "") {
    std::string s = "ply\nformat ";
    s += enc == Enc::Ascii ? "ascii"
         : enc == Enc::LE  ? "binary_little_endian"
                           : "binary_big_endian";
    s += " 1.0\ncomment made by test_io\n" + extra_header;
    for (const TElem& e : els) {
        s += "element " + e.name + " " + std::to_string(e.rows.size()) + "\n";
        for (const TProp& p : e.props)
            s += p.count_type.empty()
                     ? "property " + p.type + " " + p.name + "\n"
                     : "property list " + p.count_type + " " + p.type + " " + p.name + "\n";
    }
    s += "end_header\n";
    for (const TElem& e : els)
        for (const auto& row : e.rows) {
            std::string line;
            size_t k = 0;
            for (const TProp& p : e.props) {
                if (p.count_type.empty()) {
                    put_value(line, p.type, row.at(k++), enc);
                } else {
                    size_t cnt = static_cast<size_t>(row.at(k));
                    put_value(line, p.count_type, row.at(k++), enc);
                    for (size_t i = 0; i < cnt; ++i) put_value(line, p.type, row.at(k++), enc);
                }
            }
            REQUIRE(k == row.size());
            s += line;
            if (enc == Enc::Ascii) s += "\n";
        }
    return s;
}

TElem tetra_vertices(const std::string& type) {
    TElem v{"vertex", {{type, "x", ""}, {type, "y", ""}, {type, "z", ""}}, {}};
    const bool neg = type_info(type).is_signed;
    v.rows = {{0, 0, 0}, {100, 0, neg ? -1.0 : 1.0}, {0, 1, 2}, {3, neg ? -100.0 : 100.0, 1}};
    return v;
}

TElem tetra_faces(const std::string& ct, const std::string& it,
                  const std::string& prop = "vertex_indices") {
    return TElem{"face", {{it, prop, ct}}, {{3, 0, 2, 1}, {3, 0, 1, 3}, {4, 0, 3, 2, 1}}};
}

const std::vector<uint32_t> kTetraTri = {0, 2, 1, 0, 1, 3, 0, 3, 2, 0, 2, 1};

std::vector<double> expected_xyz(const TElem& v) {
    std::vector<double> x;
    const TypeInfo& t = type_info(v.props[0].type);
    for (const auto& r : v.rows)
        for (double c : r)
            x.push_back(t.is_float && t.size == 4 ? static_cast<double>(static_cast<float>(c)) : c);
    return x;
}

// Doubles that stress formatting: specials plus random bit patterns (finite only).
std::vector<double> tricky_doubles(size_t n) {
    std::vector<double> v = {0.0,
                             -0.0,
                             0.1,
                             -0.1,
                             1.0 / 3.0,
                             2.0 / 3.0,
                             std::numeric_limits<double>::denorm_min(),
                             -std::numeric_limits<double>::denorm_min(),
                             std::numeric_limits<double>::min(),
                             std::numeric_limits<double>::max(),
                             -std::numeric_limits<double>::max(),
                             std::numeric_limits<double>::epsilon(),
                             1e22,
                             1e23,
                             123456789.123456789,
                             9007199254740993.0,
                             5e-324,
                             1.7976931348623157e308};
    uint64_t s = 0x9E3779B97F4A7C15ull;
    while (v.size() < n) {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        double d;
        std::memcpy(&d, &s, 8);
        if (std::isfinite(d)) v.push_back(d);
        if (v.size() < n) v.push_back(static_cast<double>(s >> 11) * 0x1p-53 * 200.0 - 100.0);
    }
    v.resize(n);
    return v;
}

Mesh tricky_mesh(size_t nv) {
    Mesh m;
    m.xyz = tricky_doubles(nv * 3);
    for (uint32_t i = 0; i + 2 < nv; ++i) {
        m.tri.push_back(i);
        m.tri.push_back(static_cast<uint32_t>(nv - 1 - i));
        m.tri.push_back(i + 1);
    }
    return m;
}

}  // namespace

// =============================================================================================
TEST_CASE("mesh_format_for: the format by the file name's extension") {
    CHECK(format_of("a/b/head.OBJ") == "OBJ");
    CHECK(format_of("m.Ply") == "PLY");
    CHECK(format_of("m.off") == "OFF");
    CHECK(format_of("p.xyz") == "xyz");
    CHECK(format_of("p.txt") == "xyz");
    CHECK(format_of("p.PTS") == "xyz");
    CHECK(format_of("p.stl").empty());
    CHECK(format_of("noext").empty());
    CHECK(format_of("dir.obj/file").empty());
    CHECK(format_of(".obj").empty());  // a hidden file
    CHECK(format_of("").empty());
    CHECK(dffd_io::can_write_mesh("a.obj"));
    CHECK(dffd_io::can_write_mesh("a.PLY"));
    CHECK_FALSE(dffd_io::can_write_mesh("a.off"));
    CHECK_FALSE(dffd_io::can_write_mesh("a.xyz"));
}

TEST_CASE("the format table: each entry's sniffer, parser and writer") {
    size_t n = 0;
    const dffd_io::MeshFormat* const* table = dffd_io::mesh_formats(n);
    REQUIRE(n == 4);
    const std::string samples[] = {"0 0 0\n1 0 0\n", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
                                   "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n",
                                   "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                                   "property float z\nelement face 1\nproperty list uchar int vertex_indices\n"
                                   "end_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n"};
    for (size_t i = 0; i < n; ++i) {
        const dffd_io::MeshFormat& f = *table[i];
        INFO(f.name);
        REQUIRE(f.extensions[0] != nullptr);
        CHECK(dffd_io::mesh_format_for(std::string("a.") + f.extensions[0]) == &f);
        for (size_t k = 0; k < n; ++k)  // each sample is sniffed as its own format only
            CHECK(f.sniff(samples[k].data(), samples[k].size()) == (k == i));
        CHECK(dffd_io::sniff_mesh_format(samples[i].data(), samples[i].size()) == &f);
        Mesh m;
        std::string err;
        REQUIRE_MESSAGE(dffd_io::parse_mesh(f, samples[i].data(), samples[i].size(), "s", dffd_io::ReadOptions(), m,
                                            err),
                        err);
        CHECK(m.vertex_count() == (i == 0 ? 2u : 3u));
        CHECK(m.triangle_count() == (f.faces ? 1u : 0u));
        if (f.write) {
            TempDir tmp;
            const std::string p = tmp.path(std::string("w.") + f.extensions[0]);
            REQUIRE_MESSAGE(f.write(p, m, err), err);
            Mesh back;
            REQUIRE_MESSAGE(dffd_io::read_mesh(p, back, err), err);
            CHECK(back.xyz == m.xyz);
            CHECK(back.tri == m.tri);
        }
    }
    CHECK(dffd_io::sniff_mesh_format("hello", 5) == nullptr);
}

// =============================================================================================
TEST_CASE("xyz: values, comments, blank lines, extra columns") {
    const std::string text =
        "# header comment\n"
        "1 2 3\n"
        "\n"
        "   \t \n"
        "  -4.5e1\t+5 .25 0.1 0.2 0.3 255 0 0\n"
        "7 8 9 # trailing comment\n"
        "1e-400 -1e-400 4.9406564584124654e-324\n";
    Mesh m = parse_ok(dffd_io::parse_xyz, text);
    REQUIRE(m.vertex_count() == 4);
    CHECK(m.triangle_count() == 0);
    CHECK(m.xyz[0] == 1);
    CHECK(m.xyz[1] == 2);
    CHECK(m.xyz[2] == 3);
    CHECK(m.xyz[3] == -45);
    CHECK(m.xyz[4] == 5);
    CHECK(m.xyz[5] == 0.25);
    CHECK(m.xyz[6] == 7);
    CHECK(m.xyz[8] == 9);
    // underflow reads as a signed zero; a subnormal is exact
    CHECK(m.xyz[9] == 0.0);
    CHECK_FALSE(std::signbit(m.xyz[9]));
    CHECK(m.xyz[10] == 0.0);
    CHECK(std::signbit(m.xyz[10]));
    CHECK(m.xyz[11] == std::numeric_limits<double>::denorm_min());

    SUBCASE("BOM + CRLF gives the same") {
        Mesh c = parse_ok(dffd_io::parse_xyz, bom_crlf(text));
        CHECK(same_bits(c.xyz, m.xyz));
    }
    SUBCASE("no final newline") {
        Mesh c = parse_ok(dffd_io::parse_xyz, "1 2 3\n4 5 6");
        CHECK(c.vertex_count() == 2);
        CHECK(c.xyz[5] == 6);
    }
}

TEST_CASE("number parser: exact, no partial tokens, no non-finite values") {
    Mesh m = parse_ok(dffd_io::parse_xyz, "0.1 0.30000000000000004 1.7976931348623157e308\n");
    CHECK(m.xyz[0] == 0.1);
    CHECK(m.xyz[1] == 0.30000000000000004);
    CHECK(m.xyz[2] == std::numeric_limits<double>::max());
    const char* bad[] = {"1.0abc 2 3", "1 2 3x",       "0x10 0 0",   "1e 0 0",    "1..2 0 0",
                         "--1 0 0",    "+-1 0 0",      "+ 1 2",      "1 2 inf",   "nan 1 2",
                         "1 2 -nan",   "infinity 1 2", "nan(1) 1 2", "1e999 0 0", "1 2 3,",
                         "1,0 2 3",    "one 2 3"};
    for (const char* s : bad) {
        INFO("input: " << std::string(s));
        std::string err = parse_fail(dffd_io::parse_xyz, s);
        CHECK(starts_with(err, "t:1: "));
    }
    CHECK(contains(parse_fail(dffd_io::parse_xyz, "1.0abc 2 3"), "'1.0abc'"));
    CHECK(contains(parse_fail(dffd_io::parse_xyz, "1 2 inf"), "non-finite"));
    CHECK(contains(parse_fail(dffd_io::parse_xyz, "1e999 0 0"), "out of range"));
    // extra columns are skipped whatever their value, but must be numbers
    CHECK(parse_ok(dffd_io::parse_xyz, "1 2 3 nan 1e999 -4\n").xyz ==
          std::vector<double>({1, 2, 3}));
    CHECK(parse_fail(dffd_io::parse_xyz, "0 0 0\n1 2 3 abc\n") ==
          "t:2: unexpected 'abc' after the 3 coordinates");
}

TEST_CASE("text check: a bad byte at any position of a line is found, good UTF-8 passes") {
    const std::string line = "# 0123456789abcdefghijklmnopqrstuvwxyz";
    const unsigned char bad[] = {0x00, 0x01, 0x08, 0x0e, 0x1f, 0x7f,
                                 0x80, 0xbf, 0xc0, 0xc1, 0xf5, 0xff};
    for (unsigned char c : bad)
        for (size_t pos = 2; pos <= line.size(); ++pos) {
            std::string l = line;
            l.insert(pos, 1, static_cast<char>(c));
            INFO("byte " << static_cast<int>(c) << " at " << pos);
            std::string err = parse_fail(dffd_io::parse_xyz, "1 2 3\n" + l + "\n4 5 6\n");
            CHECK(starts_with(err, "t:2: "));
            CHECK((contains(err, "binary data") || contains(err, "invalid UTF-8")));
            // same through the other text readers
            CHECK(starts_with(parse_fail(dffd_io::parse_obj, "v 1 2 3\n" + l + "\n"), "t:2: "));
            CHECK(starts_with(parse_fail(dffd_io::parse_off, "OFF\n" + l + "\n1 0 0\n1 2 3\n"),
                              "t:2: "));
            CHECK(starts_with(parse_fail(dffd_io::parse_ply, "ply\n" + l + "\n"), "t:2: "));
        }
    const char* bad_seq[] = {"\xE0\x80\x80", "\xED\xA0\x80", "\xF4\x90\x80\x80", "\xC3",
                             "\xE2\x82",     "\xF0\x9F\x98", "\xC3\xC3"};
    for (const char* q : bad_seq) {
        INFO("sequence " << std::string(q).size() << " bytes");
        CHECK(contains(parse_fail(dffd_io::parse_xyz, "1 2 3\n# x" + std::string(q) + "\n"),
                       "t:2: invalid UTF-8"));
        CHECK(contains(parse_fail(dffd_io::parse_xyz, "1 2 3\n# x" + std::string(q)),
                       "t:2: invalid UTF-8"));
    }
    const char* good[] = {"\t",
                          "\v",
                          "\f",
                          "\r",
                          " ",
                          "~",
                          "\xC3\xA9",
                          "\xE2\x82\xAC",
                          "\xF0\x9F\x98\x80",
                          "\xF4\x8F\xBF\xBF"};
    for (const char* q : good)
        for (size_t pos = 2; pos <= line.size(); ++pos) {
            std::string l = line;
            l.insert(pos, q);
            Mesh m = parse_ok(dffd_io::parse_xyz, "1 2 3\n" + l + "\n4 5 6");
            CHECK(m.vertex_count() == 2);
        }
}

TEST_CASE("integer tokens: overflow and partial tokens are errors") {
    const std::string tri = "v 0 0 0\nv 1 0 0\nv 0 1 0\n";
    CHECK(contains(parse_fail(dffd_io::parse_obj, tri + "f 1 2 9223372036854775808\n"),
                   "t:4: bad face vertex"));
    CHECK(contains(parse_fail(dffd_io::parse_obj, tri + "f 1 2 9223372036854775807\n"),
                   "t:4: face index 9223372036854775807 out of range (1..3)"));
    CHECK(contains(parse_fail(dffd_io::parse_obj, tri + "f 1 2 -9223372036854775807\n"),
                   "out of range (-3..-1)"));
    CHECK(contains(parse_fail(dffd_io::parse_obj, tri + "f 1 2 -\n"), "bad face vertex '-'"));
    CHECK(contains(parse_fail(dffd_io::parse_obj, tri + "f 1 2 3x\n"), "bad face vertex '3x'"));
    CHECK(contains(parse_fail(dffd_io::parse_obj, tri + "f 1 2 3.0\n"), "bad face vertex '3.0'"));
    CHECK(parse_ok(dffd_io::parse_obj, tri + "f +1 2 3/4\n").tri ==
          std::vector<uint32_t>({0, 1, 2}));
    const std::string off = "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n";
    CHECK(contains(parse_fail(dffd_io::parse_off, off + "3 0 1 2x\n"), "t:6: bad face index '2x'"));
    CHECK(contains(parse_fail(dffd_io::parse_off, off + "3 0 1 -1\n"),
                   "face index -1 out of range (0..2)"));
    CHECK(contains(parse_fail(dffd_io::parse_off, off + "3 0 1 99999999999999999999\n"),
                   "bad face index"));
    CHECK(parse_ok(dffd_io::parse_off, off + "3 0 +1 2\n").tri == std::vector<uint32_t>({0, 1, 2}));
}

TEST_CASE("number parser and writer ignore the C locale") {
    const char* names[] = {"de_DE.UTF-8", "de_DE.utf8", "de_DE",
                           "fr_FR.UTF-8", "fr_FR.utf8", "ru_RU.UTF-8"};
    const char* got = nullptr;
    for (const char* n : names)
        if (std::setlocale(LC_ALL, n)) {
            got = n;
            break;
        }
    if (!got) {
        MESSAGE("no locale with a decimal comma installed: locale test skipped");
        return;
    }
    CHECK(std::strcmp(std::localeconv()->decimal_point, ",") == 0);
    Mesh m = parse_ok(dffd_io::parse_xyz, "1.5 2.25 -3.125\n");
    parse_fail(dffd_io::parse_xyz, "1,5 2 3\n");
    TempDir tmp;
    std::string err;
    m.tri.clear();
    CHECK(dffd_io::write_obj(tmp.path("l.obj"), m, err));
    std::string text = slurp(tmp.path("l.obj"));
    std::setlocale(LC_ALL, "C");
    REQUIRE(m.vertex_count() == 1);
    CHECK(m.xyz[0] == 1.5);
    CHECK(m.xyz[1] == 2.25);
    CHECK(m.xyz[2] == -3.125);
    CHECK(contains(text, "v 1.5 2.25 -3.125\n"));
}

// =============================================================================================
TEST_CASE("OBJ: fan triangulation, index forms, negative indices, ignored statements") {
    const std::string text =
        "# test\n"
        "mtllib x.mtl\n"
        "o thing\n"
        "v 0 0 0\n"
        "v 1 0 0\n"
        "v 1 1 0 1.0\n"             // w
        "v 0 1 0 0.5 0.25 0.125\n"  // vertex colour
        "v -1 0.5 0\n"
        "vt 0 0\n"
        "vn 0 0 1\n"
        "vp 0.5\n"
        "g grp\n"
        "usemtl m\n"
        "s off\n"
        "f 1 2 3 4\n"                    // quad -> 2
        "f 1/1/1 2/1/1 3/1 4//1 5//1\n"  // pentagon -> 3
        "f -1 -2 -3\n"                   // 5 4 3
        "l 1 2\n"
        "p 1\n"
        "v 2 2 2 # inline comment\n"
        "f -1 1 2\n"  // 6 1 2
        "f\t3 4 5  \n";
    Mesh m = parse_ok(dffd_io::parse_obj, text);
    REQUIRE(m.vertex_count() == 6);
    const std::vector<double> xyz = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0, -1, 0.5, 0, 2, 2, 2};
    CHECK(m.xyz == xyz);
    const std::vector<uint32_t> tri = {0, 1, 2, 0, 2, 3,           // quad
                                       0, 1, 2, 0, 2, 3, 0, 3, 4,  // pentagon
                                       4, 3, 2,                    // negative
                                       5, 0, 1,                    // negative after a new vertex
                                       2, 3, 4};
    CHECK(m.tri == tri);

    SUBCASE("BOM + CRLF gives the same") {
        Mesh c = parse_ok(dffd_io::parse_obj, bom_crlf(text));
        CHECK(same_bits(c.xyz, m.xyz));
        CHECK(c.tri == m.tri);
    }
    SUBCASE("vertices only is fine for the parser") {
        Mesh c = parse_ok(dffd_io::parse_obj, "v 1 2 3\n");
        CHECK(c.vertex_count() == 1);
        CHECK(c.triangle_count() == 0);
    }
}

TEST_CASE("OBJ: message carries the line and the range") {
    std::string text;
    for (int i = 0; i < 8; ++i) text += "v 0 0 " + std::to_string(i) + "\n";
    text += "f 1 2 3\n#\nf 1 2 9\n";  // line 11
    CHECK(parse_fail(dffd_io::parse_obj, text, "head.obj") ==
          "head.obj:11: face index 9 out of range (1..8)");
    CHECK(contains(parse_fail(dffd_io::parse_obj, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 -4 2\n"),
                   "t:4: face index -4"));
    CHECK(contains(parse_fail(dffd_io::parse_obj, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3/a\n"),
                   "bad face vertex '3/a'"));
    CHECK(
        contains(parse_fail(dffd_io::parse_obj, "v 0 0 0\nf 1 1 99999999999999999999\n"), "t:2:"));
}

// =============================================================================================
TEST_CASE("OFF: header variants, counts, comments, fan triangulation, colours ignored") {
    const std::string text =
        "OFF\n"
        "# comment\n"
        "\n"
        "6 3 0\n"
        "0 0 0\n"
        "1 0 0\n"
        "1 1 0 # comment\n"
        "0 1 0\n"
        "-1 0.5 0\n"
        "2 2 2\n"
        "4 0 1 2 3\n"
        "5 0 1 2 3 4 255 0 0\n"
        "3 5 4 3 0.1 0.2 0.3 0.4\n";
    Mesh m = parse_ok(dffd_io::parse_off, text);
    REQUIRE(m.vertex_count() == 6);
    CHECK(m.xyz == std::vector<double>({0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0, -1, 0.5, 0, 2, 2, 2}));
    CHECK(m.tri == std::vector<uint32_t>({0, 1, 2, 0, 2, 3, 0, 1, 2, 0, 2, 3, 0, 3, 4, 5, 4, 3}));

    SUBCASE("BOM + CRLF gives the same") {
        Mesh c = parse_ok(dffd_io::parse_off, bom_crlf(text));
        CHECK(same_bits(c.xyz, m.xyz));
        CHECK(c.tri == m.tri);
    }
    SUBCASE("variants with per-vertex extras, counts on the header line") {
        const char* headers[] = {"COFF", "NOFF", "CNOFF", "STOFF", "STCOFF", "STNOFF", "STCNOFF"};
        for (const char* h : headers) {
            INFO(std::string(h));
            std::string t =
                std::string(h) +
                " 3 1 0\n0 0 0 0.1 0.2 0.3 1\n1 0 0 0.1 0.2 0.3 1\n0 1 0 1 2 3 4\n3 0 1 2\n";
            Mesh c = parse_ok(dffd_io::parse_off, t);
            CHECK(c.xyz == std::vector<double>({0, 0, 0, 1, 0, 0, 0, 1, 0}));
            CHECK(c.tri == std::vector<uint32_t>({0, 1, 2}));
        }
    }
    SUBCASE("edge count optional") {
        Mesh c = parse_ok(dffd_io::parse_off, "OFF\n3 1\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n");
        CHECK(c.triangle_count() == 1);
    }
    SUBCASE("zero faces is fine for the parser") {
        Mesh c = parse_ok(dffd_io::parse_off, "OFF\n2 0 0\n0 0 0\n1 0 0\n");
        CHECK(c.vertex_count() == 2);
        CHECK(c.triangle_count() == 0);
    }
}

// =============================================================================================
TEST_CASE("PLY: every scalar type for x,y,z; ascii, little and big endian agree") {
    for (const TypeInfo& t : kTypes) {
        INFO("coordinate type " << t.name);
        TElem v = tetra_vertices(t.name);
        std::vector<TElem> els = {v, tetra_faces("uchar", "int")};
        Mesh a = parse_ok(dffd_io::parse_ply, make_ply(Enc::Ascii, els));
        Mesh le = parse_ok(dffd_io::parse_ply, make_ply(Enc::LE, els));
        Mesh be = parse_ok(dffd_io::parse_ply, make_ply(Enc::BE, els));
        CHECK(a.xyz == expected_xyz(v));
        CHECK(a.tri == kTetraTri);
        CHECK(same_bits(le.xyz, a.xyz));
        CHECK(same_bits(be.xyz, a.xyz));
        CHECK(le.tri == a.tri);
        CHECK(be.tri == a.tri);
    }
    // a float coordinate that is not a short decimal: ascii rounds to float like binary stores it
    TElem v{"vertex",
            {{"float", "x", ""}, {"float", "y", ""}, {"double", "z", ""}},
            {{0.1, 1.0 / 3.0, 0.1}}};
    Mesh a = parse_ok(dffd_io::parse_ply, make_ply(Enc::Ascii, {v}));
    Mesh b = parse_ok(dffd_io::parse_ply, make_ply(Enc::BE, {v}));
    CHECK(a.xyz[0] == static_cast<double>(0.1f));
    CHECK(a.xyz[2] == 0.1);
    CHECK(same_bits(a.xyz, b.xyz));
}

TEST_CASE("PLY: every integer type for list counts and indices") {
    int combos = 0;
    for (const TypeInfo& ct : kTypes) {
        if (ct.is_float) continue;
        for (const TypeInfo& it : kTypes) {
            if (it.is_float) continue;
            INFO("list " << ct.name << " " << it.name);
            std::vector<TElem> els = {tetra_vertices("float"), tetra_faces(ct.name, it.name)};
            for (Enc e : {Enc::Ascii, Enc::LE, Enc::BE}) {
                Mesh m = parse_ok(dffd_io::parse_ply, make_ply(e, els));
                CHECK(m.tri == kTetraTri);
                CHECK(m.vertex_count() == 4);
            }
            ++combos;
        }
    }
    CHECK(combos == 144);
}

TEST_CASE("PLY: extra properties, lists, other elements and comments are skipped") {
    TElem v{"vertex",
            {{"float", "nx", ""},
             {"double", "z", ""},
             {"float", "extra", "uchar"},  // a list on the vertex element
             {"double", "x", ""},
             {"uchar", "red", ""},
             {"short", "y", ""}},
            {{0.5, 3, 2, 7, 8, 1, 200, -2},
             {0, 0, 0, 0, 0, 0},
             {1, 1, 1, 9, 2, 3, 5},
             {0, 6, 3, 1, 2, 3, 10, 5, 6}}};
    TElem edge{"edge", {{"int", "vertex1", ""}, {"int", "vertex2", ""}}, {{0, 1}, {1, 2}}};
    TElem mat{"material", {{"uchar", "rgb", "uint"}}, {{3, 1, 2, 3}, {0}}};
    TElem f{
        "face",
        {{"float", "texcoord", "uchar"}, {"uint", "vertex_index", "ushort"}, {"int", "flags", ""}},
        {{2, 0.5, 0.5, 3, 0, 1, 2, 7}, {0, 4, 0, 1, 2, 3, -1}}};
    const std::vector<double> xyz = {1, -2, 3, 0, 0, 0, 2, 5, 1, 10, 6, 6};
    const std::vector<uint32_t> tri = {0, 1, 2, 0, 1, 2, 0, 2, 3};
    const std::string extra = "obj_info generated\ncomment another one\n";
    for (Enc e : {Enc::Ascii, Enc::LE, Enc::BE}) {
        for (int order = 0; order < 2; ++order) {
            INFO("encoding " << static_cast<int>(e) << " order " << order);
            std::vector<TElem> els =
                order == 0 ? std::vector<TElem>{mat, v, edge, f} : std::vector<TElem>{f, v, mat};
            Mesh m = parse_ok(dffd_io::parse_ply, make_ply(e, els, extra));
            CHECK(m.xyz == xyz);
            CHECK(m.tri == tri);
        }
    }
}

TEST_CASE("PLY: BOM + CRLF header and body; empty face element; no face element") {
    std::vector<TElem> els = {tetra_vertices("double"), tetra_faces("uchar", "uint")};
    std::string ascii = make_ply(Enc::Ascii, els);
    Mesh a = parse_ok(dffd_io::parse_ply, ascii);
    Mesh c = parse_ok(dffd_io::parse_ply, bom_crlf(ascii));
    CHECK(same_bits(c.xyz, a.xyz));
    CHECK(c.tri == a.tri);
    // binary file whose header has CRLF line ends
    std::string bin = make_ply(Enc::LE, els);
    size_t body = bin.find("end_header\n") + 11;
    std::string crlf_bin = bom_crlf(bin.substr(0, body)).substr(3) + bin.substr(body);
    Mesh b = parse_ok(dffd_io::parse_ply, crlf_bin);
    CHECK(same_bits(b.xyz, a.xyz));
    CHECK(b.tri == a.tri);

    TElem noface{"face", {{"int", "vertex_indices", "uchar"}}, {}};
    Mesh d = parse_ok(dffd_io::parse_ply, make_ply(Enc::LE, {tetra_vertices("float"), noface}));
    CHECK(d.vertex_count() == 4);
    CHECK(d.triangle_count() == 0);
    Mesh e = parse_ok(dffd_io::parse_ply, make_ply(Enc::BE, {tetra_vertices("float")}));
    CHECK(e.vertex_count() == 4);
}

TEST_CASE("PLY binary: errors carry byte offsets") {
    std::vector<TElem> els = {tetra_vertices("float"), tetra_faces("uchar", "int")};
    std::string bin = make_ply(Enc::LE, els);
    const size_t data = bin.find("end_header\n") + 11;
    SUBCASE("truncated inside the face element") {
        std::string cut = bin.substr(0, bin.size() - 5);
        std::string err = parse_fail(dffd_io::parse_ply, cut, "m.ply");
        // faces start at data+48; face 0 and 1 take 13 bytes each, face 2 starts at data+74
        CHECK(err == "m.ply: byte " + std::to_string(data + 48 + 26 + 1) +
                         ": file truncated in element 'face' (declared 3, read 2): list "
                         "'vertex_indices' has 4 items of 4 bytes, " +
                         std::to_string(17 - 5 - 1) + " bytes left");
    }
    SUBCASE("index out of range, big endian") {
        els[1].rows[1] = {3, 0, 1, 4};
        const std::string be = make_ply(Enc::BE, els);
        const size_t be_data = be.find("end_header\n") + 11;
        std::string err = parse_fail(dffd_io::parse_ply, be, "m.ply");
        CHECK(err == "m.ply: byte " + std::to_string(be_data + 48 + 13 + 1 + 8) +
                         ": face index 4 out of range (0..3)");
    }
    SUBCASE("negative index in a signed type") {
        els[1].rows[0] = {3, 0, -1, 2};
        CHECK(contains(parse_fail(dffd_io::parse_ply, make_ply(Enc::LE, els)),
                       "face index -1 out of range"));
    }
    SUBCASE("infinite coordinate") {
        els[0].rows[2][1] = std::numeric_limits<double>::infinity();
        std::string err = parse_fail(dffd_io::parse_ply, make_ply(Enc::LE, els), "m.ply");
        CHECK(err == "m.ply: byte " + std::to_string(data + 24 + 4) +
                         ": non-finite coordinate in vertex 2");
    }
    SUBCASE("face with two vertices") {
        els[1].rows[0] = {2, 0, 1};
        CHECK(contains(parse_fail(dffd_io::parse_ply, make_ply(Enc::LE, els)), "has 2 vertices"));
    }
}

// =============================================================================================
namespace {
struct Broken {
    const char* file;
    const char* where;  // what follows the file name: ":<line>:" or ": byte <offset>:"
    const char* what;   // a key phrase of the cause
};
const Broken kBroken[] = {
    {"xyz_garbage.xyz", ":3:", "expected 3 numbers, got 'abc'"},
    {"xyz_two_numbers.xyz", ":2:", "expected 3 numbers, got 2"},
    {"xyz_partial_token.xyz", ":1:", "'1.0abc'"},
    {"xyz_nan.xyz", ":3:", "non-finite"},
    {"xyz_inf.xyz", ":1:", "non-finite"},
    {"xyz_overflow.xyz", ":1:", "out of range"},
    {"xyz_empty.xyz", ":1:", "empty file"},
    {"xyz_only_comments.xyz", ":3:", "no vertices"},
    {"xyz_binary.xyz", ":2:", "binary data"},
    {"xyz_latin1.xyz", ":1:", "invalid UTF-8"},
    {"xyz_decimal_comma.xyz", ":1:", "'1,5'"},
    {"xyz_crlf_bom.xyz", ":3:", "got 2"},
    {"obj_bad_face_ref.obj", ":4:", "bad face vertex '1/1/1/1'"},
    {"obj_bad_utf8.obj", ":1:", "invalid UTF-8"},
    {"obj_binary.obj", ":2:", "invalid UTF-8"},
    {"obj_crlf_bom.obj", ":3:", "face index 3 out of range (1..2)"},
    {"obj_empty.obj", ":1:", "empty file"},
    {"obj_face_garbage.obj", ":4:", "bad face vertex 'three'"},
    {"obj_forward_ref.obj", ":1:", "out of range"},
    {"obj_index_range.obj", ":12:", "face index 9 out of range (1..8)"},
    {"obj_index_zero.obj", ":4:", "face index 0"},
    {"obj_nan.obj", ":2:", "non-finite"},
    {"obj_negative_range.obj", ":4:", "face index -4 out of range (-3..-1)"},
    {"obj_no_vertices.obj", ":2:", "no vertices"},
    {"obj_overflow.obj", ":2:", "out of range"},
    {"obj_partial_number.obj", ":1:", "'1.0abc'"},
    {"obj_short_vertex.obj", ":2:", "expected 3 coordinates"},
    {"obj_two_vertex_face.obj", ":4:", "face with 2 vertices"},
    {"obj_unknown_keyword.obj", ":2:", "unknown keyword 'hello'"},
    {"obj_vertex_garbage.obj", ":2:", "got 'x'"},
    {"obj_vertex_trailing.obj", ":1:", "unexpected 'foo'"},
    {"off_4off.off", ":1:", "unsupported OFF variant"},
    {"off_bad_counts.off", ":2:", "counts"},
    {"off_binary.off", ":1:", "binary OFF"},
    {"off_empty.off", ":1:", "empty file"},
    {"off_extra_data.off", ":7:", "extra data"},
    {"off_face_garbage.off", ":6:", "bad face index 'x'"},
    {"off_face_short.off", ":7:", "face declares 4 vertices but lists 3"},
    {"off_face_two.off", ":6:", "face with 2 vertices"},
    {"off_huge_counts.off", ":2:", "declared 4000000000 vertices"},
    {"off_index_range.off", ":7:", "face index 4 out of range (0..3)"},
    {"off_nan.off", ":4:", "non-finite"},
    {"off_negative_count.off", ":2:", "counts, got '-3'"},
    {"off_no_header.off", ":1:", "missing OFF header"},
    {"off_truncated_faces.off", ":7:", "truncated: declared 2 faces, read 1"},
    {"off_truncated_vertices.off", ":5:", "truncated: declared 4 vertices, read 2"},
    {"off_zero_vertices.off", ":2:", "no vertices"},
    {"ply_ascii_extra_data.ply", ":15:", "extra data"},
    {"ply_ascii_face_two.ply", ":14:", "face with 2 vertices"},
    {"ply_ascii_float_overflow.ply", ":12:", "out of range for float"},
    {"ply_ascii_garbage.ply", ":11:", "got 'abc'"},
    {"ply_ascii_huge_count.ply", ":3:", "declares 4000000000"},
    {"ply_ascii_index_range.ply", ":14:", "face index 4 out of range (0..3)"},
    {"ply_ascii_list_short.ply", ":14:", "declares 4 items"},
    {"ply_ascii_nan.ply", ":12:", "non-finite"},
    {"ply_ascii_too_few_values.ply", ":11:", "too few values"},
    {"ply_ascii_too_many_values.ply", ":10:", "too many values"},
    {"ply_ascii_truncated.ply", ":15:", "file truncated in element 'face' (declared 3, read 1)"},
    {"ply_ascii_uchar_range.ply", ":13:", "out of range for uchar"},
    {"ply_bad_format.ply", ":2:", "unknown PLY format"},
    {"ply_bad_magic.ply", ":1:", "not a PLY file"},
    {"ply_bad_version.ply", ":2:", "version"},
    {"ply_bin_huge_count.ply", ":3:", "declares 4000000000"},
    {"ply_bin_huge_list.ply", ": byte 208:", "truncated in element 'face'"},
    {"ply_bin_index_range.ply", ": byte 236:", "face index 7 out of range (0..3)"},
    {"ply_bin_nan.ply", ": byte 204:", "non-finite"},
    {"ply_bin_negative_count.ply", ": byte 204:", "negative list count"},
    {"ply_bin_no_end_header.ply", ":5:", "end_header"},
    {"ply_bin_trailing.ply", ": byte 269:", "unexpected data"},
    {"ply_bin_truncated_face.ply",
     ": byte 269:", "file truncated in element 'face' (declared 6, read 4)"},
    {"ply_bin_truncated_vertex.ply", ":3:", "truncated"},
    {"ply_count_overflow.ply", ":3:", "bad element count"},
    {"ply_empty.ply", ":1:", "empty file"},
    {"ply_float_index.ply", ":8:", "not an integer type"},
    {"ply_missing_z.ply", ":3:", "no property 'z'"},
    {"ply_no_end_header.ply", ":4:", "end_header"},
    {"ply_no_vertex.ply", ":5:", "no 'vertex' element"},
    {"ply_unknown_keyword.ply", ":3:", "unknown header keyword 'elemant'"},
    {"ply_unknown_type.ply", ":4:", "unknown type 'int64'"},
};
}  // namespace

TEST_CASE("broken corpus: every file fails with file, location and cause") {
    const std::string dir = kIoDir + "/bad";
    REQUIRE(fs::is_directory(dir));
    std::set<std::string> listed;
    for (const Broken& b : kBroken) {
        INFO("file " << std::string(b.file));
        listed.insert(b.file);
        const std::string path = dir + "/" + b.file;
        REQUIRE(fs::exists(path));
        Mesh m;
        std::string err;
        // through the file layer: message starts with the path as given
        CHECK_FALSE(dffd_io::read_points(path, m, err));
        INFO("read_points: " << err);
        CHECK(starts_with(err, path + b.where + " "));
        CHECK(contains(err, b.what));
        CHECK(m.xyz.empty());
        CHECK(m.tri.empty());
        std::string err2;
        CHECK_FALSE(dffd_io::read_mesh(path, m, err2));
        if (format_of(b.file) == "xyz")
            CHECK(err2 ==
                  path + ": a point file (xyz) has no faces; a mesh must be OBJ, OFF or PLY");
        else
            CHECK(err2 == err);
        // in memory, named by the bare file name
        std::string text = slurp(path);
        ParseFn fn = parser_for(b.file);
        REQUIRE((fn != nullptr));
        std::string err3 = parse_fail(fn, text, b.file);
        INFO("parse: " << err3);
        CHECK(starts_with(err3, std::string(b.file) + b.where + " "));
        CHECK(contains(err3, b.what));
    }
    // every file in the folder is in the table
    for (const auto& e : fs::directory_iterator(dir)) {
        INFO("unlisted corpus file " << e.path().filename().string());
        CHECK(listed.count(e.path().filename().string()) == 1);
    }
}

TEST_CASE("the example messages, verbatim") {
    const std::string dir = kIoDir + "/bad/";
    auto msg = [&](const char* f) {
        Mesh m;
        std::string err;
        std::string text = slurp(dir + f);
        parser_for(f)(text.data(), text.size(), f, m, err);
        return err;
    };
    CHECK(msg("obj_index_range.obj") == "obj_index_range.obj:12: face index 9 out of range (1..8)");
    CHECK(msg("xyz_garbage.xyz") == "xyz_garbage.xyz:3: expected 3 numbers, got 'abc'");
    CHECK(msg("ply_bin_truncated_face.ply") ==
          "ply_bin_truncated_face.ply: byte 269: file truncated in element 'face' (declared 6, "
          "read 4)");
}

// =============================================================================================
TEST_CASE("absurd declared counts are rejected without a large allocation") {
    const std::string bin_vertex = make_ply(Enc::LE, {tetra_vertices("float")});
    auto replace = [](std::string s, const std::string& from, const std::string& to) {
        size_t p = s.find(from);
        REQUIRE(p != std::string::npos);
        return s.replace(p, from.size(), to);
    };
    struct Case {
        const char* label;
        ParseFn fn;
        std::string text;
        const char* what;
    };
    std::string face_list =
        make_ply(Enc::LE, {tetra_vertices("float"), tetra_faces("uint", "int")});
    // first face's count (uint, little endian) becomes 0xFFFFFFF0
    {
        size_t data = face_list.find("end_header\n") + 11 + 48;
        face_list[data] = '\xF0';
        face_list[data + 1] = face_list[data + 2] = face_list[data + 3] = '\xFF';
    }
    const Case cases[] = {
        {"ply ascii 4e9 vertices", dffd_io::parse_ply,
         "ply\nformat ascii 1.0\nelement vertex 4000000000\nproperty float x\nproperty float y\n"
         "property float z\nend_header\n0 0 0\n",
         "declares 4000000000"},
        {"ply binary 2^62 vertices", dffd_io::parse_ply,
         replace(bin_vertex, "element vertex 4", "element vertex 4611686018427387904"),
         "too many vertices (4611686018427387904)"},
        {"ply binary 2^63-1 faces", dffd_io::parse_ply,
         replace(make_ply(Enc::BE, {tetra_vertices("float"), tetra_faces("uchar", "int")}),
                 "element face 3", "element face 9223372036854775807"),
         "declares 9223372036854775807"},
        {"ply binary zero-size skipped element with a huge count", dffd_io::parse_ply,
         replace(bin_vertex, "end_header", "element nothing 9223372036854775807\nend_header"),
         nullptr},
        {"ply binary list of 4e9 indices", dffd_io::parse_ply, face_list, "4294967280 items"},
        {"off 4e9 vertices", dffd_io::parse_off, "OFF\n4000000000 1 0\n0 0 0\n",
         "declared 4000000000"},
        {"off 1e18 faces", dffd_io::parse_off,
         "OFF\n3 1000000000000000000 0\n0 0 0\n1 0 0\n0 1 0\n", "1000000000000000000 faces"},
        {"off face of 1e9 vertices", dffd_io::parse_off,
         "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n1000000000 0 1 2\n",
         "declares 1000000000 vertices but lists 3"},
    };
    for (const Case& c : cases) {
        INFO(std::string(c.label));
        Mesh m;
        std::string err;
        g_largest = 0;
        const double t0 = dffd_platform_seconds();
        g_watch = true;
        bool ok = c.fn(c.text.data(), c.text.size(), "big", m, err);
        g_watch = false;
        const double dt = dffd_platform_seconds() - t0;
        INFO("message: " << err << "; largest allocation " << g_largest.load() << " bytes; " << dt
                         << " s");
        if (c.what) {
            CHECK_FALSE(ok);
            CHECK(contains(err, c.what));
            CHECK(m.xyz.empty());
        } else {
            CHECK(ok);  // an element with no properties takes no bytes: skipped, not looped
            CHECK(m.vertex_count() == 4);
        }
        CHECK(g_largest.load() < 4096);
        if (dt > 0.5) MESSAGE(c.label << " took " << dt << " s");
    }
}

// =============================================================================================
TEST_CASE("files: by extension, by content, errors from the file layer") {
    const std::string good = kIoDir + "/good/";
    Mesh m;
    std::string err;
    SUBCASE("quad + pentagon OBJ") {
        REQUIRE(dffd_io::read_mesh(good + "quad_pent.obj", m, err));
        CHECK(m.vertex_count() == 7);
        CHECK(m.tri == std::vector<uint32_t>({0, 1, 2, 0, 2, 3, 0, 3, 4, 0, 4, 5, 0, 5, 6}));
    }
    SUBCASE("cube OFF") {
        REQUIRE(dffd_io::read_mesh(good + "cube.off", m, err));
        CHECK(m.vertex_count() == 8);
        CHECK(m.triangle_count() == 12);
    }
    SUBCASE("ascii and binary PLY files agree") {
        Mesh b;
        REQUIRE(dffd_io::read_mesh(good + "tetra_ascii.ply", m, err));
        REQUIRE(dffd_io::read_mesh(good + "tetra_le.ply", b, err));
        CHECK(m.triangle_count() == 4);
        CHECK(same_bits(m.xyz, b.xyz));
        CHECK(m.tri == b.tri);
    }
    SUBCASE("BOM + CRLF OBJ without a final newline") {
        REQUIRE(dffd_io::read_mesh(good + "bom_crlf.obj", m, err));
        CHECK(m.xyz == std::vector<double>({0, 0, 0, 1, 0, 0, 0, 1, 0}));
        CHECK(m.tri == std::vector<uint32_t>({0, 1, 2}));
    }
    SUBCASE("points") {
        REQUIRE(dffd_io::read_points(good + "points.xyz", m, err));
        CHECK(m.xyz == std::vector<double>({1, 2, 3, 4, 5, 6, 7, 8, 9}));
        CHECK_FALSE(dffd_io::read_mesh(good + "points.xyz", m, err));
        CHECK(starts_with(err, good + "points.xyz: "));
        CHECK(contains(err, "no faces"));
    }
    SUBCASE("read_points on a mesh drops the faces; read_mesh needs a face") {
        REQUIRE(dffd_io::read_points(good + "tetra_le.ply", m, err));
        CHECK(m.vertex_count() == 4);
        CHECK(m.tri.empty());
        REQUIRE(dffd_io::read_points(good + "points_only.obj", m, err));
        CHECK(m.vertex_count() == 2);
        CHECK_FALSE(dffd_io::read_mesh(good + "points_only.obj", m, err));
        CHECK(err == good + "points_only.obj: no faces (a mesh needs at least one triangle)");
        CHECK(m.xyz.empty());
    }
    SUBCASE("unknown extension: sniffed") {
        const char* meshes[] = {"sniff_ply.dat", "sniff_off.dat", "sniff_obj.dat"};
        for (const char* f : meshes) {
            INFO(std::string(f));
            CHECK(dffd_io::read_mesh(good + f, m, err));
            CHECK(m.triangle_count() >= 1);
        }
        REQUIRE(dffd_io::read_points(good + "sniff_xyz.dat", m, err));
        CHECK(m.vertex_count() == 3);
        CHECK_FALSE(dffd_io::read_mesh(good + "sniff_xyz.dat", m, err));
        CHECK(contains(err, "point file"));
    }
    SUBCASE("unknown extension and content") {
        TempDir tmp;
        std::string p = tmp.path("junk.bin");
        REQUIRE(dffd_io::write_text(p, "hello world\n", err));
        CHECK_FALSE(dffd_io::read_points(p, m, err));
        CHECK(starts_with(err, p + ": unknown format"));
    }
    SUBCASE("missing file, directory") {
        CHECK_FALSE(dffd_io::read_mesh(good + "nope.obj", m, err));
        CHECK(starts_with(err, good + "nope.obj: cannot open"));
        CHECK_FALSE(dffd_io::read_points(kIoDir, m, err));
        CHECK(err == kIoDir + ": is a directory");
    }
}

// =============================================================================================
TEST_CASE("round trip: write then read gives identical bits and faces") {
    TempDir tmp;
    const Mesh m = tricky_mesh(400);
    std::string err;
    for (int kind = 0; kind < 3; ++kind) {
        const char* name = kind == 0 ? "r.obj" : kind == 1 ? "r_bin.ply" : "r_ascii.ply";
        INFO(std::string(name));
        const std::string p = tmp.path(name);
        bool ok = kind == 0 ? dffd_io::write_obj(p, m, err)
                            : dffd_io::write_ply(p, m, /*ascii=*/kind == 2, err);
        INFO("message: " << err);
        REQUIRE(ok);
        Mesh back;
        REQUIRE(dffd_io::read_mesh(p, back, err));
        CHECK(same_bits(back.xyz, m.xyz));
        CHECK(back.tri == m.tri);
        // and via the in-memory parser of that format
        const std::string text = slurp(p);
        Mesh again = parse_ok(parser_for(p), text);
        CHECK(same_bits(again.xyz, m.xyz));
        if (kind == 0) {
            CHECK(contains(text, "\nv 0 -0 0.1\n"));  // shortest form; the sign of zero is kept
            CHECK(contains(text, "\nf 1 400 2\n"));
        }
        if (kind == 1) CHECK(contains(text, "format binary_little_endian 1.0\n"));
        if (kind == 2) CHECK(contains(text, "format ascii 1.0\n"));
    }
    CHECK(tmp.entries() == std::vector<std::string>({"r.obj", "r_ascii.ply", "r_bin.ply"}));

    SUBCASE("write_mesh by extension") {
        REQUIRE(dffd_io::write_mesh(tmp.path("w.PLY"), m, err));
        CHECK(starts_with(slurp(tmp.path("w.PLY")), "ply\nformat binary_little_endian"));
        REQUIRE(dffd_io::write_mesh(tmp.path("w.obj"), m, err));
        CHECK(starts_with(slurp(tmp.path("w.obj")), "# "));
        CHECK_FALSE(dffd_io::write_mesh(tmp.path("w.stl"), m, err));
        CHECK(starts_with(err, tmp.path("w.stl") + ": "));
        CHECK_FALSE(fs::exists(tmp.path("w.stl")));
    }
    SUBCASE("larger than the write buffer") {
        const Mesh big = tricky_mesh(100000);
        for (bool ascii : {false, true}) {
            REQUIRE(dffd_io::write_ply(tmp.path("big.ply"), big, ascii, err));
            Mesh back;
            REQUIRE(dffd_io::read_mesh(tmp.path("big.ply"), back, err));
            CHECK(same_bits(back.xyz, big.xyz));
            CHECK(back.tri == big.tri);
        }
        REQUIRE(dffd_io::write_obj(tmp.path("big.obj"), big, err));
        Mesh back;
        REQUIRE(dffd_io::read_mesh(tmp.path("big.obj"), back, err));
        CHECK(same_bits(back.xyz, big.xyz));
        CHECK(back.tri == big.tri);
    }
    SUBCASE("write_text") {
        REQUIRE(dffd_io::write_text(tmp.path("t.txt"), "a\nb\n", err));
        CHECK(slurp(tmp.path("t.txt")) == "a\nb\n");
    }
}

TEST_CASE("a failed write leaves neither the file nor a temporary") {
    TempDir tmp;
    const Mesh good = tricky_mesh(10);
    std::string err;
    SUBCASE("directory does not exist") {
        const std::string p = tmp.path("no/such/dir/out.obj");
        CHECK_FALSE(dffd_io::write_obj(p, good, err));
        CHECK(starts_with(err, p + ": cannot create output"));
        CHECK_FALSE(dffd_io::write_ply(p, good, false, err));
        CHECK_FALSE(dffd_io::write_text(p, "x", err));
        CHECK(starts_with(err, p + ": "));
        CHECK(tmp.entries().empty());
    }
    SUBCASE("invalid meshes are refused") {
        Mesh bad_index = good;
        bad_index.tri[4] = 10;
        Mesh nan = good;
        nan.xyz[7] = std::nan("");
        Mesh inf = good;
        inf.xyz[0] = -std::numeric_limits<double>::infinity();
        Mesh ragged = good;
        ragged.xyz.pop_back();
        Mesh ragged_tri = good;
        ragged_tri.tri.pop_back();
        Mesh empty;
        struct C {
            const Mesh* m;
            const char* what;
        } cases[] = {{&bad_index, "triangle 1 refers to vertex 10, but the mesh has 10 vertices"},
                     {&nan, "vertex 2 has a non-finite coordinate"},
                     {&inf, "vertex 0 has a non-finite coordinate"},
                     {&ragged, "not a multiple of 3"},
                     {&ragged_tri, "not a multiple of 3"},
                     {&empty, "no vertices"}};
        for (const C& c : cases) {
            INFO(std::string(c.what));
            for (int kind = 0; kind < 3; ++kind) {
                const std::string p = tmp.path(kind == 0 ? "o.obj" : "o.ply");
                bool ok = kind == 0 ? dffd_io::write_obj(p, *c.m, err)
                                    : dffd_io::write_ply(p, *c.m, kind == 2, err);
                CHECK_FALSE(ok);
                CHECK(starts_with(err, p + ": refusing to write: "));
                CHECK(contains(err, c.what));
            }
            CHECK_FALSE(dffd_io::write_mesh(tmp.path("o.obj"), *c.m, err));
            CHECK(tmp.entries().empty());
        }
    }
    SUBCASE("an existing file is not touched by a refused write") {
        const std::string p = tmp.path("keep.obj");
        REQUIRE(dffd_io::write_obj(p, good, err));
        const std::string before = slurp(p);
        Mesh bad = good;
        bad.tri[0] = 99;
        CHECK_FALSE(dffd_io::write_obj(p, bad, err));
        CHECK(slurp(p) == before);
        CHECK(tmp.entries() == std::vector<std::string>({"keep.obj"}));
    }
}

// =============================================================================================
TEST_CASE("the real meshes read with their known counts") {
    struct R {
        const char* file;
        size_t v, f;
    } meshes[] = {
        {"head_cgal.obj", 1487, 2918}, {"bunny.obj", 1839, 3674}, {"face_nefertiti.obj", 299, 562},
        {"head_man.obj", 3680, 7288}, {"lion_head.obj", 8356, 16674}};
    for (const R& r : meshes) {
        // Bundled in data/ (data/PROVENANCE.md): a missing one is a failure, not a skip.
        const std::string p = std::string(DFFD_DATA_DIR) + "/" + r.file;
        INFO(p);
        REQUIRE_MESSAGE(fs::exists(p), "missing bundled mesh " << p);
        Mesh m;
        std::string err;
        REQUIRE_MESSAGE(dffd_io::read_mesh(p, m, err), err);
        CHECK(m.vertex_count() == r.v);
        CHECK(m.triangle_count() == r.f);
        for (double c : m.xyz) REQUIRE(std::isfinite(c));
        for (uint32_t i : m.tri) REQUIRE(i < r.v);
        Mesh pts;
        REQUIRE(dffd_io::read_points(p, pts, err));
        CHECK(same_bits(pts.xyz, m.xyz));
        CHECK(pts.tri.empty());
    }
}

// =============================================================================================
// Timing for a 1e6-vertex mesh (2e6 triangles). Not run by default: test_io --no-skip -tc="*1e6*"
TEST_CASE("timing: 1e6-vertex OBJ and binary PLY" * doctest::skip()) {
    TempDir tmp;
    const size_t n = 1000000;
    Mesh m;
    m.xyz.resize(3 * n);
    uint64_t s = 12345;
    for (double& c : m.xyz) {
        s = s * 6364136223846793005ull + 1442695040888963407ull;
        c = static_cast<double>(s >> 11) * 0x1p-53 * 2.0 - 1.0;
    }
    for (uint32_t i = 0; i + 2 < n; ++i) {  // two triangles per vertex, about 2e6
        const uint32_t t[6] = {i,     i + 1, i + 2,
                               i + 2, i + 1, static_cast<uint32_t>((i * 7919ull) % n)};
        m.tri.insert(m.tri.end(), t, t + 6);
    }
    std::string err;
    for (int kind = 0; kind < 2; ++kind) {
        const std::string p = tmp.path(kind == 0 ? "big.obj" : "big.ply");
        double t0 = dffd_platform_seconds();
        REQUIRE(dffd_io::write_mesh(p, m, err));
        double t1 = dffd_platform_seconds();
        Mesh back;
        REQUIRE(dffd_io::read_mesh(p, back, err));
        double t2 = dffd_platform_seconds();
        CHECK(same_bits(back.xyz, m.xyz));
        CHECK(back.tri == m.tri);
        MESSAGE(p << ": " << static_cast<double>(fs::file_size(p)) / 1e6 << " MB, "
                  << m.vertex_count() << " vertices, " << m.triangle_count() << " triangles; write "
                  << (t1 - t0) << " s, read " << (t2 - t1) << " s");
    }
}

// =============================================================================================
TEST_CASE("displacements: written by the fit, read back to the same doubles; bad lines named") {
    TempDir tmp;
    const double d[9] = {0.1, -0.0, 1e-300, 3, -2.5e10, 0x1.fffffffffffffp-3, 0, 0, 7};
    std::string err;
    const std::string p = tmp.path("d.txt");
    REQUIRE(dffd_io::write_displacements(p, d, 3, {"two lines", "of comment\x01"}, err));
    const std::string text = slurp(p);
    CHECK(starts_with(text, "# two lines\n# of comment?\n0 0.10000000000000001 -0 1e-300\n1 3 -25000000000 "));
    std::vector<double> back;
    REQUIRE_MESSAGE(dffd_io::read_displacements(p, 5, back, err), err);
    REQUIRE(back.size() == 15);
    CHECK(same_bits(std::vector<double>(back.begin(), back.begin() + 9), std::vector<double>(d, d + 9)));
    CHECK(back[9] == 0);  // controls 3 and 4 are not listed: they stay put
    struct Bad {
        const char* text;
        const char* message;
    };
    for (const Bad& b : {Bad{"1 2 3\n", "e.txt:1: expected 'i dx dy dz' (4 values), got 3 values"},
                         Bad{"\xEF\xBB\xBF# c\r\n\r\nx 0 0 0\r\n",
                             "e.txt:3: expected 'i dx dy dz': 'x' is not a control index"},
                         Bad{"+1 0 0 0\n", "e.txt:1: expected 'i dx dy dz': '+1' is not a control index"},
                         Bad{"1 0 +-5 0\n", "e.txt:1: expected 'i dx dy dz': '+-5' is not a finite number"},
                         Bad{"1 0 nan 0\n", "e.txt:1: expected 'i dx dy dz': 'nan' is not a finite number"},
                         Bad{"4 0 0 0\n", "e.txt:1: control index 4 out of range (0..3)"},
                         Bad{"1 0 0 0\n# again\n1 1 1 1\n", "e.txt:3: control 1 given twice (first at line 1)"},
                         Bad{"1 0\x02 0 0\n", "e.txt:1: binary data (control byte 0x02)"}}) {
        CAPTURE(b.text);
        std::vector<double> dp(3, 1.0);
        CHECK_FALSE(dffd_io::parse_displacements(b.text, std::strlen(b.text), "e.txt", 4, dp, err));
        CHECK(err == b.message);
        CHECK(dp.empty());
    }
    const std::string tiny = "2 1e-400 -1e-400 0 # underflow: a signed zero, as in every reader\n";
    REQUIRE(dffd_io::parse_displacements(tiny.data(), tiny.size(), "t.txt", 4, back, err));
    CHECK(back[6] == 0);
    CHECK(std::signbit(back[7]));
}

TEST_CASE("image lists: paths trimmed, comments and blank lines skipped, relative to the list") {
    TempDir tmp;
    const std::string list = tmp.path("list.txt");
    std::string err;
    const std::string absolute = tmp.path("b#1.pgm");  // the scratch directory's path is absolute
    REQUIRE(dffd_io::write_text(list, "\xEF\xBB\xBF# views\r\n  a.ppm \r\n\n" + absolute + "\n", err));
    std::vector<dffd_io::ListedImage> images;
    REQUIRE_MESSAGE(dffd_io::read_image_list(list, images, err), err);
    REQUIRE(images.size() == 2);
    CHECK(images[0].path == tmp.path("a.ppm"));
    CHECK(images[0].line == 2);
    CHECK(images[1].path == absolute);  // kept as it is, and a '#' inside a path is part of it
    CHECK(images[1].line == 4);
    const std::string bad = "a.ppm\nb\x01.ppm\n";
    CHECK_FALSE(dffd_io::parse_image_list(bad.data(), bad.size(), "l.txt", images, err));
    CHECK(err == "l.txt:2: binary data (control byte 0x01)");
    CHECK(images.empty());
    CHECK_FALSE(dffd_io::parse_image_list("# none\n", 7, "l.txt", images, err));
    CHECK(err == "l.txt: no images listed");
}

// ---------------------------------------------------------------------------------------------
// Attributes kept (ReadOptions::keep_source) and given back by the writers.

TEST_CASE("keep_source, OBJ: every line but v and vn as it was, vn recomputed, LF and no BOM") {
    // A unit square as a quad (two fan triangles) and a triangle beside it; a per-vertex vn, a
    // per-face vn (index 5), an unused vn (6); BOM and CRLF.
    const std::string in =
        "\xEF\xBB\xBF# square\r\nmtllib m.mtl\r\no sq\r\nv 0 0 0\r\nv 1 0 0 # a comment\r\nv 1 1 0\r\nv 0 1 0\r\n"
        "v 2 0 0 0.5 0.5 0.5\r\nvt 0 0\r\nvt 1 1\r\n"
        "vn 9 9 9\r\nvn 9 9 9\r\nvn 9 9 9\r\nvn 9 9 9\r\nvn 9 9 9\r\nvn 0 0 -1\r\nvn 0.5 0.5 0\r\n"
        "g a\r\nusemtl skin\r\ns 1\r\nf 1/1/1 2/2/2 3/1/3 4/2/4\r\nf 2//6 5//6 3//6\r\n";
    dffd_io::ReadOptions keep;
    keep.keep_source = true;
    Mesh m;
    std::string err;
    REQUIRE_MESSAGE(dffd_io::parse_mesh(*dffd_io::mesh_format_for("x.obj"), in.data(), in.size(), "in.obj", keep, m, err), err);
    REQUIRE(m.attributes.source);
    CHECK(std::string(dffd_io::source_format(m)) == "OBJ");
    REQUIRE(m.vertex_count() == 5);
    REQUIRE(m.triangle_count() == 3);
    // Lift every vertex by z = 2 (normals unchanged: +z), and vertex 4 (the fifth) to z = 3.
    for (size_t i = 0; i < 5; ++i) m.xyz[3 * i + 2] = 2;
    m.xyz[14] = 3;
    TempDir tmp;
    REQUIRE_MESSAGE(dffd_io::write_obj(tmp.path("o.obj"), m, err), err);
    // The triangle (2, 5, 3) with 5 raised: its normal is ((0,0,1) x ... ) computed here.
    const double a[3] = {1, 0, 2}, b[3] = {2, 0, 3}, c[3] = {1, 1, 2};
    const double e1[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]}, e2[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
    double n[3] = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]};
    const double len = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    const std::string out = slurp(tmp.path("o.obj"));
    std::vector<std::string> lines;
    {
        std::istringstream s(out);
        std::string l;
        while (std::getline(s, l)) lines.push_back(l);
    }
    CHECK(out.find('\r') == std::string::npos);
    CHECK(out.compare(0, 3, "\xEF\xBB\xBF") != 0);
    REQUIRE(lines.size() == 22);
    CHECK(lines[0] == "# square");
    CHECK(lines[1] == "mtllib m.mtl");
    CHECK(lines[3] == "v 0 0 2");
    CHECK(lines[4] == "v 1 0 2 # a comment");
    CHECK(lines[7] == "v 2 0 3 0.5 0.5 0.5");
    CHECK(lines[8] == "vt 0 0");
    // vn 1..4 (the quad's corners): +z; vn 6 (every corner of the triangle) the triangle's.
    CHECK(lines[10] == "vn 0 0 1");
    CHECK(lines[13] == "vn 0 0 1");
    CHECK(lines[14] == "vn 9 9 9");  // vn 5: no face refers to it
    {
        double x, y, z;
        REQUIRE(std::sscanf(lines[15].c_str(), "vn %lf %lf %lf", &x, &y, &z) == 3);
        CHECK(std::fabs(x - n[0] / len) < 1e-15);
        CHECK(std::fabs(y - n[1] / len) < 1e-15);
        CHECK(std::fabs(z - n[2] / len) < 1e-15);
    }
    CHECK(lines[16] == "vn 0.5 0.5 0");  // no face refers to it
    CHECK(lines[20] == "f 1/1/1 2/2/2 3/1/3 4/2/4");
    CHECK(lines[21] == "f 2//6 5//6 3//6");
    // A mesh that is not the source's any more is refused, and nothing is written.
    Mesh other = m;
    other.tri[0] = 4;
    CHECK_FALSE(dffd_io::write_obj(tmp.path("bad.obj"), other, err));
    CHECK(err.find("is not that mesh moved") != std::string::npos);
    CHECK_FALSE(fs::exists(tmp.path("bad.obj")));
    // A plain OBJ has no source and is written as before.
    const std::string plain = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
    Mesh p;
    REQUIRE(dffd_io::parse_mesh(*dffd_io::mesh_format_for("x.obj"), plain.data(), plain.size(), "p.obj", keep, p, err));
    CHECK_FALSE(p.attributes.source);
}

TEST_CASE("keep_source, PLY: header and values kept, x y z and normals new, encodings and precisions") {
    // Big-endian binary: vertex x y z (float), nx ny nz (float), an ushort, a uchar red; a face
    // with its index list and an int; an extra element with a double and a list.
    auto be = [](std::string& s, uint64_t v, int n) {
        for (int i = n - 1; i >= 0; --i) s += static_cast<char>((v >> (8 * i)) & 0xFF);
    };
    auto bef = [&](std::string& s, float f) {
        uint32_t u;
        std::memcpy(&u, &f, 4);
        be(s, u, 4);
    };
    std::string in =
        "ply\nformat binary_big_endian 1.0\ncomment kept\nelement vertex 3\nproperty float x\nproperty float y\n"
        "property float z\nproperty float nx\nproperty float ny\nproperty float nz\nproperty ushort label\n"
        "property uchar red\nelement face 1\nproperty list uchar int vertex_indices\nproperty int flags\n"
        "element extra 1\nproperty double w\nproperty list uchar short ids\nend_header\n";
    const float P[3][3] = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
    for (int i = 0; i < 3; ++i) {
        for (int k = 0; k < 3; ++k) bef(in, P[i][k]);
        for (int k = 0; k < 3; ++k) bef(in, 7.0f);
        be(in, 1000 + i, 2);
        be(in, 200 + i, 1);
    }
    be(in, 3, 1);
    for (int i = 0; i < 3; ++i) be(in, i, 4);
    be(in, static_cast<uint64_t>(-5) & 0xFFFFFFFF, 4);
    {
        double w = 2.5;
        uint64_t u;
        std::memcpy(&u, &w, 8);
        be(in, u, 8);
    }
    be(in, 2, 1);
    be(in, 0xFFFF, 2);  // -1
    be(in, 42, 2);
    dffd_io::ReadOptions keep;
    keep.keep_source = true;
    Mesh m;
    std::string err;
    const dffd_io::MeshFormat& ply = *dffd_io::mesh_format_for("x.ply");
    REQUIRE_MESSAGE(dffd_io::parse_mesh(ply, in.data(), in.size(), "in.ply", keep, m, err), err);
    REQUIRE(m.attributes.source);
    TempDir tmp;
    // Unmoved, default options: the same bytes except the normals (now +z: 0 0 1).
    REQUIRE_MESSAGE(dffd_io::write_mesh(tmp.path("same.ply"), m, err), err);
    std::string want = in;
    {
        const size_t data = in.find("end_header\n") + 11;
        std::string norm;
        bef(norm, 0.0f);
        bef(norm, 0.0f);
        bef(norm, 1.0f);
        for (int i = 0; i < 3; ++i) want.replace(data + static_cast<size_t>(i) * 27 + 12, 12, norm);
    }
    CHECK(slurp(tmp.path("same.ply")) == want);
    // ascii, double: the header's types of x y z nx ny nz change, the rest does not.
    dffd_io::WriteOptions o;
    o.ply_encoding = dffd_io::WriteOptions::Encoding::Ascii;
    o.ply_precision = dffd_io::WriteOptions::Precision::Double;
    m.xyz[0] = 0.1;  // not a float
    REQUIRE_MESSAGE(dffd_io::write_mesh(tmp.path("a.ply"), m, o, err), err);
    const std::string a = slurp(tmp.path("a.ply"));
    CHECK(a ==
          "ply\nformat ascii 1.0\ncomment kept\nelement vertex 3\nproperty double x\nproperty double y\n"
          "property double z\nproperty double nx\nproperty double ny\nproperty double nz\nproperty ushort label\n"
          "property uchar red\nelement face 1\nproperty list uchar int vertex_indices\nproperty int flags\n"
          "element extra 1\nproperty double w\nproperty list uchar short ids\nend_header\n"
          "0.1 0 0 0 0 1 1000 200\n1 0 0 0 0 1 1001 201\n0 1 0 0 0 1 1002 202\n3 0 1 2 -5\n2.5 2 -1 42\n");
    // Read back with its source: the same positions; written in binary again: big-endian kept?
    // No: an ascii source's binary is little-endian.
    Mesh back;
    REQUIRE(dffd_io::parse_mesh(ply, a.data(), a.size(), "a.ply", keep, back, err));
    CHECK(back.xyz == m.xyz);
    o.ply_encoding = dffd_io::WriteOptions::Encoding::Binary;
    o.ply_precision = dffd_io::WriteOptions::Precision::Default;
    REQUIRE(dffd_io::write_mesh(tmp.path("b.ply"), back, o, err));
    CHECK(slurp(tmp.path("b.ply")).find("format binary_little_endian 1.0\n") != std::string::npos);
    // A float PLY cannot take a coordinate beyond the float range: refused, nothing written.
    Mesh big = m;
    big.xyz[4] = 1e300;
    CHECK_FALSE(dffd_io::write_mesh(tmp.path("big.ply"), big, err));
    CHECK(err.find("float range") != std::string::npos);
    CHECK_FALSE(fs::exists(tmp.path("big.ply")));
    o.ply_precision = dffd_io::WriteOptions::Precision::Double;
    CHECK(dffd_io::write_mesh(tmp.path("big.ply"), big, o, err));
}
