// libFuzzer target: the XYZ reader (dffd_io::parse_xyz) on arbitrary bytes.
#include "fuzz_mesh.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    return fuzz::run_mesh_parser(dffd_io::parse_xyz, data, size);
}
