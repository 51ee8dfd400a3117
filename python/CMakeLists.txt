# The Python module `magrec` (pybind11 from Debian, for /usr/bin/python3), built as
# build/python/magrec*.so, its pytest tests (python/tests/) and the example notebook
# (examples/notebook.ipynb, executed with Debian's nbconvert) registered with CTest.
# Use from the build tree: PYTHONPATH=build/python /usr/bin/python3 -c "import magrec".
file(GLOB MAGREC_PYTHON_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bindings/*.cpp)
# NO_EXTRAS: no LTO (a slow link on 2 cores for no measured gain in a thin binding layer).
pybind11_add_module(magrec_python NO_EXTRAS ${MAGREC_PYTHON_SOURCES})
set_target_properties(magrec_python PROPERTIES OUTPUT_NAME magrec LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/python)
# Python 3.11's object.h trips -Wnull-dereference inside the Py_INCREF the bindings inline.
target_compile_options(magrec_python PRIVATE ${MAGREC_WARNINGS} -Wno-null-dereference)
# toml++: simulate() turns a dict case into the TOML text the case reader checks.
target_link_libraries(magrec_python PRIVATE magrec tomlplusplus::tomlplusplus)

if(MAGREC_BUILD_TESTS)
  add_test(NAME python.pytest
           COMMAND ${Python_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/tests)
  set_tests_properties(python.pytest PROPERTIES LABELS python TIMEOUT 240
    ENVIRONMENT "PYTHONPATH=${PROJECT_BINARY_DIR}/python;MAGREC_TEST_DATA_DIR=${PROJECT_SOURCE_DIR}/tests/data;MAGREC_CLI=$<TARGET_FILE:magrec_cli>")
  # The notebook runs in examples/ (nbconvert's working directory is the notebook's); the executed
  # copy, with its outputs, and the figures it writes go to build/python/notebook/.
  add_test(NAME python.notebook
           COMMAND ${Python_EXECUTABLE} -m nbconvert --to notebook --execute --ExecutePreprocessor.timeout=300
                   --ExecutePreprocessor.kernel_name=python3 --output-dir ${PROJECT_BINARY_DIR}/python/notebook
                   ${PROJECT_SOURCE_DIR}/examples/notebook.ipynb)
  set_tests_properties(python.notebook PROPERTIES LABELS python TIMEOUT 300
    # PYDEVD_...: ipykernel 6.17 warns on stderr that its debugger sees frozen modules.
    ENVIRONMENT "PYTHONPATH=${PROJECT_BINARY_DIR}/python;PYDEVD_DISABLE_FILE_VALIDATION=1;MAGREC_NOTEBOOK_OUT=${PROJECT_BINARY_DIR}/python/notebook/magrec-out")
endif()
