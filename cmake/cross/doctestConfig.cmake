# dffd: doctest for a cross build (cmake/toolchain-cross-linux.cmake). doctest is header-only;
# Debian's own package files name /usr/include outright, which would put the build machine's C
# library headers on the target's include path. This target points at the directory of links
# that the toolchain file made, which holds doctest/ and nothing of the C library.
if(NOT TARGET doctest::doctest)
  if(NOT EXISTS "${DFFD_CROSS_HEADERS}/include/doctest/doctest.h")
    set(doctest_FOUND FALSE)
    set(doctest_NOT_FOUND_MESSAGE "doctest/doctest.h not found (Debian's doctest-dev)")
    return()
  endif()
  add_library(doctest::doctest INTERFACE IMPORTED)
  set_target_properties(doctest::doctest PROPERTIES
    INTERFACE_INCLUDE_DIRECTORIES "${DFFD_CROSS_HEADERS}/include")
endif()
set(doctest_FOUND TRUE)
