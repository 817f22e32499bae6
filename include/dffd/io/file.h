// dffd_io files: the one whole-file reader and the atomic writers every format goes through (the
// platform layer does the system calls). Messages start with the path, e.g.
//     "scan.xyz: cannot open: No such file or directory"
// Outputs are written to a temporary beside the path and renamed over it only when complete: a
// failed write leaves neither the file nor the temporary, and an existing file stays as it was.
#ifndef DFFD_IO_FILE_H
#define DFFD_IO_FILE_H

#include <cstddef>
#include <string>
#include <vector>

struct dffd_platform_out;

namespace dffd_io {

// A whole file's bytes (followed by a NUL byte that size does not count).
class FileBytes {
public:
    FileBytes() = default;
    ~FileBytes();
    FileBytes(const FileBytes&) = delete;
    FileBytes& operator=(const FileBytes&) = delete;
    const char* chars() const { return reinterpret_cast<const char*>(data_); }
    const unsigned char* bytes() const { return data_; }
    size_t size() const { return size_; }

private:
    friend bool read_file(const std::string& path, FileBytes& out, std::string& err);
    unsigned char* data_ = nullptr;
    size_t size_ = 0;
};

// Reads a regular file whole; false with "<path>: <why>" in err.
bool read_file(const std::string& path, FileBytes& out, std::string& err);

// Writes `size` bytes as the whole file, atomically.
bool write_file(const std::string& path, const void* data, size_t size, std::string& err);
bool write_text(const std::string& path, const std::string& text, std::string& err);

// An output file written piece by piece through a buffer, atomically: nothing appears at the path
// before commit() succeeds, and a writer destroyed without it removes its temporary.
class OutputFile {
public:
    OutputFile();
    ~OutputFile();
    OutputFile(const OutputFile&) = delete;
    OutputFile& operator=(const OutputFile&) = delete;
    bool open(const std::string& path, std::string& err);
    // Room for at least k bytes at cur(); advance() past what was written there.
    void need(size_t k) {
        if (buf_.size() - len_ < k) flush();
        if (buf_.size() - len_ < k) buf_.resize(len_ + k);
    }
    char* cur() { return buf_.data() + len_; }
    void advance(char* to) { len_ = static_cast<size_t>(to - buf_.data()); }
    void put(const char* s, size_t k);
    void put(const std::string& s) { put(s.data(), s.size()); }
    // Writes out what is buffered, renames the file into place and closes it.
    bool commit(std::string& err);

private:
    void flush();
    dffd_platform_out* out_ = nullptr;
    std::string path_;
    std::vector<char> buf_;
    size_t len_ = 0;
    bool failed_ = false;
};

}  // namespace dffd_io

#endif
