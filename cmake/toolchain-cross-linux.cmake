# dffd: the part of the cross toolchain files that the targets share (Debian's cross g++ and
# qemu-user). Included by toolchain-<triple>.cmake after it has set DFFD_CROSS_TRIPLE (the GNU
# triple: the compilers' prefix and the sysroot /usr/<triple>) and DFFD_CROSS_QEMU (the user-mode
# emulator that runs the target's programs on the build machine).
#
# Every program is linked statically, so the emulator needs no target libraries at run time.
# The target's libraries and headers come from /usr/<triple> only. The header-only libraries
# (Eigen, nanoflann, doctest) are the build machine's, from its /usr/include: they are reached
# through a directory of symbolic links in the build tree that holds nothing else, so that
# /usr/include itself (the build machine's C library headers) is never on the include path.
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_C_COMPILER ${DFFD_CROSS_TRIPLE}-gcc)
set(CMAKE_CXX_COMPILER ${DFFD_CROSS_TRIPLE}-g++)
set(CMAKE_EXE_LINKER_FLAGS_INIT -static)

set(CMAKE_FIND_ROOT_PATH /usr/${DFFD_CROSS_TRIPLE})
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE ONLY)

# ctest prefixes every test whose command is a target with this; the shell tests get a wrapper
# (tests/CMakeLists.txt). -L: the sysroot, should anything be linked dynamically after all.
find_program(DFFD_CROSS_QEMU_PATH ${DFFD_CROSS_QEMU})
if(NOT DFFD_CROSS_QEMU_PATH)
  set(DFFD_CROSS_QEMU_PATH ${DFFD_CROSS_QEMU})
endif()
set(CMAKE_CROSSCOMPILING_EMULATOR ${DFFD_CROSS_QEMU_PATH} -L /usr/${DFFD_CROSS_TRIPLE})

# The header-only libraries. try_compile reads this file again in a scratch project, which
# needs none of them.
get_property(_dffd_in_try_compile GLOBAL PROPERTY IN_TRY_COMPILE)
if(NOT _dffd_in_try_compile)
  set(DFFD_CROSS_HEADERS "${CMAKE_BINARY_DIR}/host-header-libs")
  file(MAKE_DIRECTORY "${DFFD_CROSS_HEADERS}/include" "${DFFD_CROSS_HEADERS}/share/eigen3")
  foreach(_dffd_link include/eigen3 include/doctest include/nanoflann.hpp share/eigen3/cmake)
    if(EXISTS "/usr/${_dffd_link}" AND NOT EXISTS "${DFFD_CROSS_HEADERS}/${_dffd_link}")
      file(CREATE_LINK "/usr/${_dffd_link}" "${DFFD_CROSS_HEADERS}/${_dffd_link}" SYMBOLIC)
    endif()
  endforeach()
  # Eigen's own package files locate the headers relative to themselves, so they are found
  # through the links. doctest's name /usr/include outright: a replacement of ours instead.
  list(APPEND CMAKE_FIND_ROOT_PATH "${DFFD_CROSS_HEADERS}")
  set(doctest_DIR "${CMAKE_CURRENT_LIST_DIR}/cross" CACHE PATH "doctest's package files for a cross build")
endif()
