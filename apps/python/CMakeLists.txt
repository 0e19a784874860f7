# The Python module `tsrl` (docs/python.md): tsrl_core under pybind11, no libtorch. The package
# is assembled in build/python/tsrl (the extension _tsrl plus the pure-Python __init__.py), so
# `PYTHONPATH=build/python python3 -c "import tsrl"` works right after the build.
# Debian's python3 (where python3-numpy and python3-pybind11 are), not a python3 earlier on PATH.
if(NOT Python_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python_EXECUTABLE /usr/bin/python3)
endif()
find_package(Python 3 REQUIRED COMPONENTS Interpreter Development.Module)
find_package(pybind11 2.10 CONFIG REQUIRED)

set(TSRL_PYTHON_DIR ${CMAKE_BINARY_DIR}/python/tsrl)
# NO_EXTRAS: no link-time optimisation (it would re-optimise all of tsrl_core at every link).
pybind11_add_module(tsrl_python NO_EXTRAS module.cpp)
target_link_libraries(tsrl_python PRIVATE tsrl_core)
set_target_properties(tsrl_python PROPERTIES OUTPUT_NAME _tsrl LIBRARY_OUTPUT_DIRECTORY
                      ${TSRL_PYTHON_DIR} CXX_VISIBILITY_PRESET hidden)
# Copied at configure time and again whenever it changes (configure_file tracks its input).
configure_file(${CMAKE_CURRENT_SOURCE_DIR}/tsrl/__init__.py ${TSRL_PYTHON_DIR}/__init__.py COPYONLY)
