// libFuzzer target: the OFF reader (dffd_io::parse_off) on arbitrary bytes.
#include "fuzz_mesh.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    return fuzz::run_mesh_parser(dffd_io::parse_off, data, size);
}
