# The one-call fit's examples (dffd/simple.h, dffd/fitter.hpp), built and run by the tests.
enable_language(C)
add_executable(example_fit_simple_c fit_simple.c)
target_link_libraries(example_fit_simple_c PRIVATE dffd_platform m)
target_compile_options(example_fit_simple_c PRIVATE -Wall -Wextra -Werror=implicit-function-declaration ${DFFD_FP_FLAGS})
set_target_properties(example_fit_simple_c PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON LINKER_LANGUAGE CXX)
add_test(NAME example_fit_simple_c COMMAND example_fit_simple_c)

add_executable(example_fit_simple fit_simple.cpp)
target_link_libraries(example_fit_simple PRIVATE dffd_platform dffd_io)
target_compile_options(example_fit_simple PRIVATE ${DFFD_WARNINGS} ${DFFD_FP_FLAGS})
# Against the CLI's fit, byte for byte (a script: not in a cross build, whose binaries need the emulator).
if(DFFD_BUILD_CLI AND NOT CMAKE_CROSSCOMPILING)
  add_test(NAME example_fit_simple COMMAND bash ${PROJECT_SOURCE_DIR}/tests/example_test.sh $<TARGET_FILE:dffd>
    $<TARGET_FILE:example_fit_simple> ${PROJECT_SOURCE_DIR}/data ${PROJECT_SOURCE_DIR})
endif()
