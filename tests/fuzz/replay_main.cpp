// Corpus replay: runs a fuzz target's LLVMFuzzerTestOneInput on every file of the directories
// (or the files) given on the command line, without libFuzzer, so the kept corpus is a regression
// test in every build (g++ plain and under ASan + UBSan). An input that breaks an invariant
// aborts, and the name of the file being run is printed first.
//
//     replay_<target> DIR_OR_FILE...
//
// Each input is copied into a buffer of exactly its size, as libFuzzer does, so a read past the
// end is caught by ASan. Files run in name order (the same order on every machine).
#include <algorithm>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>
#include <string>
#include <system_error>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size);

namespace fs = std::filesystem;

namespace {

bool read_file(const fs::path& p, std::vector<char>& out) {
    std::ifstream f(p, std::ios::binary);
    if (!f) return false;
    out.assign(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
    return !f.bad();
}

}  // namespace

int main(int argc, char** argv) {
    if (argc < 2) {
        std::fprintf(stderr, "usage: %s DIR_OR_FILE...\n", argv[0]);
        return 2;
    }
    std::vector<fs::path> files;
    for (int i = 1; i < argc; ++i) {
        std::error_code ec;
        const fs::path arg(argv[i]);
        if (fs::is_directory(arg, ec)) {
            for (const fs::directory_entry& e : fs::directory_iterator(arg, ec))
                if (e.is_regular_file(ec)) files.push_back(e.path());
            if (ec) {
                std::fprintf(stderr, "%s: %s\n", argv[i], ec.message().c_str());
                return 2;
            }
        } else if (fs::is_regular_file(arg, ec)) {
            files.push_back(arg);
        } else {
            std::fprintf(stderr, "%s: not a file or directory\n", argv[i]);
            return 2;
        }
    }
    // An empty corpus would pass without testing anything.
    if (files.empty()) {
        std::fprintf(stderr, "no inputs\n");
        return 2;
    }
    std::sort(files.begin(), files.end());
    const auto t0 = std::chrono::steady_clock::now();
    std::vector<char> bytes;
    size_t total = 0;
    for (const fs::path& p : files) {
        if (!read_file(p, bytes)) {
            std::fprintf(stderr, "%s: cannot read\n", p.string().c_str());
            return 2;
        }
        std::fprintf(stderr, "running %s (%zu bytes)\n", p.filename().string().c_str(), bytes.size());
        // Exactly size bytes on the heap (one byte for an empty input, which is never read).
        std::unique_ptr<uint8_t[]> copy(new uint8_t[bytes.empty() ? 1 : bytes.size()]);
        std::copy(bytes.begin(), bytes.end(), copy.get());
        LLVMFuzzerTestOneInput(copy.get(), bytes.size());
        total += bytes.size();
    }
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::printf("replayed %zu inputs (%zu bytes) in %.2f s\n", files.size(), total, s);
    return 0;
}
