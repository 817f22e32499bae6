# The Python module dffd (python/dffd: the package; python/src/module.cpp: its extension _dffd).
# Built into build/python/dffd, importable with PYTHONPATH=build/python; installed into
# DFFD_PYTHON_INSTALL_DIR (relative to the install prefix unless absolute), install component
# "python" (cmake --install build --component python installs the module alone).
pybind11_add_module(dffd_python MODULE src/module.cpp)
set_target_properties(dffd_python PROPERTIES OUTPUT_NAME _dffd LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/python/dffd)
target_link_libraries(dffd_python PRIVATE dffd_platform dffd_io dffd_core)
set(dffd_python_warnings -Wall -Wextra -Wshadow)
if(DFFD_WERROR)
  list(APPEND dffd_python_warnings -Werror)
endif()
target_compile_options(dffd_python PRIVATE ${dffd_python_warnings} ${DFFD_FP_FLAGS})
set(DFFD_PYTHON_FILES __init__.py _dffd.pyi py.typed)
foreach(f ${DFFD_PYTHON_FILES})
  configure_file(dffd/${f} ${CMAKE_BINARY_DIR}/python/dffd/${f} COPYONLY)
endforeach()

# Where the interpreter's own site-packages is (sysconfig's platlib: /usr/local/lib/python3.X/
# dist-packages for Debian's python3, <venv>/lib/python3.X/site-packages in a venv), relative to
# the install prefix when under it, else lib/pythonX.Y/site-packages. An absolute value installs
# there whatever the prefix.
if(NOT DEFINED DFFD_PYTHON_INSTALL_DIR)
  set(dffd_site "lib/python${Python3_VERSION_MAJOR}.${Python3_VERSION_MINOR}/site-packages")
  execute_process(COMMAND ${Python3_EXECUTABLE} -c "import sysconfig; print(sysconfig.get_path('platlib'))"
                  OUTPUT_VARIABLE dffd_platlib OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
  string(LENGTH "${CMAKE_INSTALL_PREFIX}/" dffd_prefix_len)
  string(FIND "${dffd_platlib}" "${CMAKE_INSTALL_PREFIX}/" dffd_at)
  if(dffd_platlib AND dffd_at EQUAL 0)
    string(SUBSTRING "${dffd_platlib}" ${dffd_prefix_len} -1 dffd_site)
  endif()
  set(DFFD_PYTHON_INSTALL_DIR "${dffd_site}" CACHE STRING "Where the Python package dffd is installed (relative to the prefix, or absolute)")
endif()
install(TARGETS dffd_python LIBRARY DESTINATION ${DFFD_PYTHON_INSTALL_DIR}/dffd COMPONENT python)
foreach(f ${DFFD_PYTHON_FILES})
  install(FILES dffd/${f} DESTINATION ${DFFD_PYTHON_INSTALL_DIR}/dffd COMPONENT python)
endforeach()
