// dffd command-line tool: what the commands share. Each command is one file of tools/cli, named
// after it, with its entry point declared at the end of this header and listed in main.cpp's
// table.
#ifndef DFFD_TOOLS_CLI_CLI_H
#define DFFD_TOOLS_CLI_CLI_H

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "dffd/dffd.h"
#include "dffd/io/mesh.h"
#include "dffd/platform.h"
#include "dffd/status.h"

namespace dffd_cli {

// Exit codes (documented in the README). All are below 128.
enum Exit {
    kExitOk = 0,
    kExitUsage = 2,      // bad command line
    kExitInput = 3,      // an input file is missing, unreadable or malformed
    kExitCapacity = 4,   // a limit or the memory budget is too small for the input
    kExitGeometry = 5,   // degenerate geometry, points outside the hull
    kExitNumeric = 6,    // numeric failure
    kExitOutput = 7,     // an output file could not be written
};

// Maps a core status to the exit code above.
int exit_code_for(dffd_status s);

// Prints "dffd <cmd>: <message>" on stderr and returns `code`.
int fail(const char* cmd, int code, const std::string& message);

// A core error record (dffd/status.h) as text: its message and where, e.g. "non-manifold edge
// (edge 3-7, 0-based)", "duplicate triangle (faces 2 and 9, 0-based)", "vertex index out of range
// (face 4, index 12)", "checksum mismatch (the file is corrupt), at byte 1234".
std::string describe(const dffd_error& e);

// Minimal argument scanner: positional arguments and options, each option known in advance.
struct Args {
    std::vector<std::string> positional;
    std::vector<std::pair<std::string, std::string>> options;  // name (with dashes), value
    bool has(const std::string& name) const;
    // Last value given for the option, or `fallback`.
    std::string get(const std::string& name, const std::string& fallback = "") const;
};

// Parses argv[first..argc). `with_value` and `flags` list the accepted option names (e.g.
// "-o", "--stats"). On error returns false with a message.
bool parse_args(int argc, char** argv, int first, const std::vector<std::string>& with_value,
                const std::vector<std::string>& flags, Args& out, std::string& err);

// The start of every command: parses argv[2..] with the options `with_value` and `flags` (and
// --help, -h). Prints `help` for --help (kExitOk) or after the problem for a bad command line
// (kExitUsage) and returns that code, else kGoOn: the command goes on with `args`.
constexpr int kGoOn = -1;
int parse_command(const char* cmd, const char* help, int argc, char** argv, const std::vector<std::string>& with_value,
                  std::vector<std::string> flags, Args& args);

// Strict number parsing of a whole option value.
bool parse_double(const std::string& s, double& out);
bool parse_u32(const std::string& s, uint32_t& out);

// A zero-filled, 16-byte aligned heap buffer for an arena (the CLI's init-time memory).
struct Buffer {
    void* data = nullptr;
    size_t size = 0;
    Buffer() = default;
    explicit Buffer(size_t bytes) { reset(bytes); }
    ~Buffer();
    Buffer(const Buffer&) = delete;
    Buffer& operator=(const Buffer&) = delete;
    // Frees what it held and takes `bytes` anew; false when they are not there (data null).
    bool reset(size_t bytes);
};

// A command's init-time memory for the core: a Buffer with an arena over it. reset() frees what
// it held and carves anew (a retry with larger limits); false when the memory is not there, which
// no_memory() reports.
struct ArenaMemory {
    Buffer buf;
    dffd_arena arena{};
    ArenaMemory() = default;
    explicit ArenaMemory(size_t bytes) { reset(bytes); }
    bool reset(size_t bytes) {
        const bool ok = buf.reset(bytes);
        dffd_arena_init(&arena, buf.data, buf.size);
        return ok;
    }
    bool ok() const { return buf.data != nullptr; }
};
// Prints "cannot allocate <bytes> bytes" and returns kExitCapacity.
int no_memory(const char* cmd, size_t bytes);

double now_seconds();

// The host's thread pool for the core's dffd_parallel hook (none for one thread, or when the
// threads cannot be started: the core then runs on the calling thread, with the same result).
struct Pool {
    dffd_platform_pool* p = nullptr;
    dffd_parallel par{};
    explicit Pool(uint32_t threads) {
        if (threads > 1) p = dffd_platform_pool_create(threads);
        par = dffd_platform_pool_parallel(p);
    }
    ~Pool() { dffd_platform_pool_destroy(p); }
    const dffd_parallel* hook() const { return p ? &par : nullptr; }
    uint32_t workers() const { return p ? par.workers : 1u; }
    Pool(const Pool&) = delete;
    Pool& operator=(const Pool&) = delete;
};

// --threads N (1..256; absent: one per CPU) into threads; false with err on a bad value.
bool parse_threads(const Args& args, uint32_t& threads, std::string& err);

// Appends the decimal form of v to s (fast, locale-independent).
void append_u32(std::string& s, uint32_t v);

// Checks an output path before any work is done, so that a long run does not end in a write that
// was bound to fail: the path must not be empty (kExitUsage) nor an existing directory, and its
// directory must exist and take a new file (kExitOutput; a temporary is created and removed).
// Prints the problem and returns its exit code, or returns kExitOk.
int check_output(const char* cmd, const std::string& option, const std::string& path);

// Refuses two outputs of one run that name the same file (kExitUsage), else kExitOk.
int check_distinct(const char* cmd, const std::string& option_a, const std::string& a,
                   const std::string& option_b, const std::string& b);

// The output files of a run that writes more than one, committed together. Each is written to a
// staging name beside its destination (stage() returns it; it keeps the extension, so the
// writers pick the same format), and commit() renames them over their destinations only once
// every one was written: a run that fails on its second output leaves the first destination as
// it was. Whatever was staged and not committed is removed by the destructor. (The renames
// themselves can still fail one after another; check_output beforehand makes that unlikely.)
class Outputs {
public:
    explicit Outputs(const char* cmd) : cmd_(cmd) {}
    ~Outputs();
    Outputs(const Outputs&) = delete;
    Outputs& operator=(const Outputs&) = delete;
    std::string stage(const std::string& path);
    // Prints a writer's message with the staging names replaced by the destinations, and
    // returns kExitOutput.
    int fail(const std::string& message) const;
    // Renames every staged file over its destination: kExitOk, or the failure printed and
    // kExitOutput.
    int commit();

private:
    struct File {
        std::string dest, staged;
        bool done = false;
    };
    const char* cmd_;
    std::vector<File> files_;
};

// A binding file (as `dffd freeze` writes it) loaded into memory of its own.
struct LoadedBinding {
    Buffer* mem = nullptr;
    dffd_binding b{};
    LoadedBinding() = default;
    ~LoadedBinding() { delete mem; }
    LoadedBinding(const LoadedBinding&) = delete;
    LoadedBinding& operator=(const LoadedBinding&) = delete;
};
// Reads the binding at path into out: kExitOk, or the problem printed and its exit code.
int load_binding(const char* cmd, const std::string& path, LoadedBinding& out);

// Coordinates beyond DFFD_CLOSEST_MAX_COORD in magnitude, which the closest-facet queries of
// fit, align --points and compare refuse: false with a message naming the file and the vertex.
bool check_coordinate_range(const std::string& path, const std::vector<double>& xyz, std::string& err);

// The mesh writers' options: --ply-format ascii|binary and --ply-precision float|double (both
// take a value; list them with the command's options). False with err on a bad value.
bool parse_write_options(const Args& args, dffd_io::WriteOptions& out, std::string& err);
// The help text of those options.
extern const char* const kWriteOptionsHelp;
// A model read with its attributes (ReadOptions::keep_source) whose file is of another format
// than `out_path`: says on stderr that its attributes are not kept in that output.
void note_attributes(const char* cmd, const std::string& model_path, const dffd_io::Mesh& model,
                     const std::string& out_path);

// The figures a command prints: "<name>: key=value key=value ..." (the key=value form of
// --stats), or with --json one JSON object {"command": "<name>", "key": value, ...} (numbers as
// in the key=value form, which printf's %g and %f give as JSON numbers; a non-finite one is
// null; strings quoted and escaped). Keys keep the order they were added in.
class Stats {
public:
    explicit Stats(const char* name) : name_(name) {}
    void add(const std::string& key, double v, const char* format = "%.6g");
    void add(const std::string& key, uint64_t v);
    void add(const std::string& key, uint32_t v) { add(key, (uint64_t)v); }
    void add_int(const std::string& key, int64_t v);
    void add_string(const std::string& key, const std::string& v);
    // The line (with '\n') in either form.
    std::string text(bool json) const;
    // Prints it: JSON on standard output, key=value on `kv_stream` (stderr for --stats).
    void print(bool json, FILE* kv_stream) const;

private:
    struct Item {
        std::string key, value;
        bool quoted;
    };
    const char* name_;
    std::vector<Item> items_;
};
// A stats line made by printf pieces ("name: k=v k=v ..."), printed at end(): as it is on
// stderr, or with --json converted into one JSON object ({"command": "name", "k": v, ...}: a value
// that reads as a JSON number is one, nan/inf are null, any other a string) on `json_stream`
// (standard output, unless the command writes its data there). Values must not hold spaces.
class StatsLine {
public:
    explicit StatsLine(bool json, FILE* json_stream = stdout) : json_(json), stream_(json_stream) {}
    void printf(const char* format, ...) __attribute__((format(printf, 2, 3)));
    void end();

private:
    bool json_;
    FILE* stream_;
    std::string s_;
};
// "name: k=v k=v" as one JSON object (with '\n').
std::string kv_line_to_json(const std::string& line);

// JSON string escaping (quotes not included).
std::string json_escape_text(const std::string& s);

// The distance of each point of `points` (3 per point) to the surface of `mesh` (with
// triangles): kExitOk, or the problem printed (naming the files) and its exit code.
int surface_distances(const char* cmd, const std::string& points_path, const std::vector<double>& points,
                      const std::string& mesh_path, const dffd_io::Mesh& mesh, std::vector<double>& out);
// The heatmap's scale: --max D (> 0) or 1% of the bounding-box diagonal of `xyz`. False with
// err for a bad --max.
bool heat_scale(const Args& args, const std::vector<double>& xyz, double& max, std::string& err);

int cmd_delaunay(int argc, char** argv);
int cmd_controls(int argc, char** argv);
int cmd_sibson(int argc, char** argv);
int cmd_freeze(int argc, char** argv);
int cmd_deform(int argc, char** argv);
int cmd_synth(int argc, char** argv);
int cmd_fit(int argc, char** argv);
int cmd_compare(int argc, char** argv);
int cmd_align(int argc, char** argv);
int cmd_patches(int argc, char** argv);
int cmd_render(int argc, char** argv);
int cmd_texture(int argc, char** argv);
int cmd_animate(int argc, char** argv);
int cmd_transfer(int argc, char** argv);

}  // namespace dffd_cli

#endif
