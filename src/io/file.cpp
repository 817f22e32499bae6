// dffd_io files (dffd/io/file.h): the platform layer's reads and atomic writes, with messages.
#include "dffd/io/file.h"

#include <cstring>

#include "dffd/platform.h"
#include "text.h"

namespace dffd_io {

namespace {

// The platform layer's message after the path, or `fallback` when it gave none.
std::string said(const std::string& path, const char* msg, const char* fallback) {
    return text::message(path, text::Where::file(), msg[0] ? msg : fallback);
}

}  // namespace

FileBytes::~FileBytes() { dffd_platform_free(data_); }

bool read_file(const std::string& path, FileBytes& out, std::string& err) {
    dffd_platform_free(out.data_);
    out.data_ = nullptr;
    out.size_ = 0;
    char msg[512];
    msg[0] = 0;
    if (dffd_platform_read_file(path.c_str(), &out.data_, &out.size_, msg, sizeof msg) != 0) {
        out.data_ = nullptr;
        out.size_ = 0;
        err = said(path, msg, "cannot read");
        return false;
    }
    return true;
}

bool write_file(const std::string& path, const void* data, size_t size, std::string& err) {
    char msg[512];
    msg[0] = 0;
    if (dffd_platform_write_file(path.c_str(), data, size, msg, sizeof msg) != 0) {
        err = said(path, msg, "cannot write output");
        return false;
    }
    return true;
}

bool write_text(const std::string& path, const std::string& text, std::string& err) {
    return write_file(path, text.data(), text.size(), err);
}

OutputFile::OutputFile() : buf_(1 << 20) {}

OutputFile::~OutputFile() {
    if (out_) dffd_platform_out_abort(out_);
}

bool OutputFile::open(const std::string& path, std::string& err) {
    char msg[512];
    msg[0] = 0;
    path_ = path;
    out_ = dffd_platform_out_open(path.c_str(), msg, sizeof msg);
    if (!out_) {
        err = said(path, msg, "cannot create output");
        return false;
    }
    return true;
}

void OutputFile::put(const char* s, size_t k) {
    need(k);
    std::memcpy(cur(), s, k);
    len_ += k;
}

void OutputFile::flush() {
    if (out_ && len_ && dffd_platform_out_write(out_, buf_.data(), len_) != 0) failed_ = true;
    len_ = 0;
}

bool OutputFile::commit(std::string& err) {
    flush();
    dffd_platform_out* o = out_;
    out_ = nullptr;
    if (failed_) {
        dffd_platform_out_abort(o);
        err = text::message(path_, text::Where::file(), "cannot write output (disk full or I/O error)");
        return false;
    }
    char msg[512];
    msg[0] = 0;
    if (dffd_platform_out_commit(o, msg, sizeof msg) != 0) {
        err = said(path_, msg, "cannot write output");
        return false;
    }
    return true;
}

}  // namespace dffd_io
