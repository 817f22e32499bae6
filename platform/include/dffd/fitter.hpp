// dffd host layer, C++: dffd::Fitter, an RAII owner of a one-call fit's memory and results
// (dffd/simple.h). Header only, over the C functions; no exceptions: run() returns the status
// and error() says what was wrong.
//
//   dffd::Fitter f;                       // the defaults of `dffd fit`
//   f.options().threads = 1;
//   if (f.run(V, n, F, nt, C, m, CF, mt, data) != DFFD_OK) std::puts(f.message().c_str());
//   const double* fitted = f.vertices();  // 3 per model vertex
#ifndef DFFD_FITTER_HPP
#define DFFD_FITTER_HPP

#include <string>
#include <utility>

#include "dffd/simple.h"

namespace dffd {

class Fitter {
public:
    Fitter() : h_(dffd_simple_create()) {
        dffd_simple_options_default(&options_);
        err_.status = DFFD_OK;
        err_.message = "ok";
        err_.item = err_.item2 = DFFD_ITEM_NONE;
        err_.index = err_.index2 = 0;
    }
    ~Fitter() { dffd_simple_destroy(h_); }
    Fitter(const Fitter&) = delete;
    Fitter& operator=(const Fitter&) = delete;
    Fitter(Fitter&& o) noexcept : h_(o.h_), options_(o.options_), err_(o.err_) { o.h_ = nullptr; }
    Fitter& operator=(Fitter&& o) noexcept {
        std::swap(h_, o.h_);
        std::swap(options_, o.options_);
        std::swap(err_, o.err_);
        return *this;
    }

    // The options of the next run (dffd_simple_options_default to start with).
    dffd_simple_options& options() { return options_; }

    // Fits the model to the data (dffd_simple_run); the results stay until the next run.
    dffd_status run(const double* model, uint32_t n_vertices, const uint32_t* triangles, uint32_t n_triangles,
                    const double* control, uint32_t n_control, const uint32_t* control_triangles,
                    uint32_t n_control_triangles, const dffd_fit_data& data) {
        if (!h_) {
            err_.status = DFFD_ERR_CAPACITY;
            err_.message = "cannot allocate the fit's memory";
            return err_.status;
        }
        return dffd_simple_run(h_, model, n_vertices, triangles, n_triangles, control, n_control, control_triangles,
                               n_control_triangles, &data, &options_, &err_);
    }

    const double* vertices(uint32_t* n = nullptr) const { return dffd_simple_vertices(h_, n); }
    const double* displacements(uint32_t* n_controls = nullptr) const { return dffd_simple_displacements(h_, n_controls); }
    const dffd_binding* binding() const { return dffd_simple_binding(h_); }
    const dffd_levels_report* report() const { return dffd_simple_report(h_); }
    const dffd_simple_info* info() const { return dffd_simple_get_info(h_); }
    const dffd_error& error() const { return err_; }
    // The last error as text: "<status>: <message> (<item> <index>)".
    std::string message() const {
        std::string m = std::string(dffd_status_str(err_.status)) + ": " + err_.message;
        if (err_.item != DFFD_ITEM_NONE)
            m += std::string(" (") + dffd_error_item_str(err_.item) + " " + std::to_string(err_.index) + ")";
        return m;
    }

private:
    dffd_simple* h_;
    dffd_simple_options options_;
    dffd_error err_;
};

}  // namespace dffd

#endif
