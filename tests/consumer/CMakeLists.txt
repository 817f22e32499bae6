# A downstream project: finds the installed dffd package and links its libraries.
cmake_minimum_required(VERSION 3.16)
project(dffd_consumer LANGUAGES CXX)
find_package(dffd REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE dffd::core dffd::io)
set_target_properties(consumer PROPERTIES CXX_STANDARD 17 CXX_STANDARD_REQUIRED ON)
# The package's version, to compare with the installed dffd/version.h.
target_compile_definitions(consumer PRIVATE DFFD_PACKAGE_VERSION="${dffd_VERSION}")
