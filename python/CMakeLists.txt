# The Python binding (docs/python.md): the extension atdrive._atdrive, written against the
# CPython and NumPy C APIs, linked with the static libatdrive so that the package needs no
# library path of its own, and the pure-Python package around it. The build tree holds a
# complete, importable package in ${ATD_PYTHON_PACKAGE_DIR}/.. (the tests run it there);
# `cmake --install` puts it in ATD_PYTHON_INSTALL_DIR.
set(ATD_PYTHON_PACKAGE_DIR ${CMAKE_CURRENT_BINARY_DIR}/atdrive)
Python3_add_library(atdrive_python MODULE WITH_SOABI src/_atdrive.c
                    ${PROJECT_SOURCE_DIR}/tools/converter_map.c)
set_target_properties(atdrive_python PROPERTIES OUTPUT_NAME _atdrive
  LIBRARY_OUTPUT_DIRECTORY ${ATD_PYTHON_PACKAGE_DIR} C_VISIBILITY_PRESET hidden)
# The CPython and NumPy headers are not written for -Wpedantic -Wcast-qual -Wstrict-prototypes
# (casts of method tables, the import_array macro, keyword lists as char *[] before 3.13):
# they are system headers here, and the
# module's own code gets every warning but the ones those API idioms need.
target_include_directories(atdrive_python SYSTEM PRIVATE ${Python3_INCLUDE_DIRS}
                           ${Python3_NumPy_INCLUDE_DIRS})
target_include_directories(atdrive_python PRIVATE ${PROJECT_SOURCE_DIR}/tools)
target_compile_options(atdrive_python PRIVATE ${ATD_WARNINGS} -Wno-cast-function-type
                       -Wno-missing-field-initializers
                       -Wno-write-strings)
target_link_libraries(atdrive_python PRIVATE atdrive_static Python3::NumPy)

# The pure-Python files are copied beside the module, so that the build tree's package is
# the one installed.
file(GLOB ATD_PYTHON_FILES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/atdrive/*.py
     ${CMAKE_CURRENT_SOURCE_DIR}/atdrive/*.pyi ${CMAKE_CURRENT_SOURCE_DIR}/atdrive/py.typed)
set(ATD_PYTHON_COPIES "")
foreach(f ${ATD_PYTHON_FILES})
  get_filename_component(n ${f} NAME)
  add_custom_command(OUTPUT ${ATD_PYTHON_PACKAGE_DIR}/${n}
    COMMAND ${CMAKE_COMMAND} -E copy_if_different ${f} ${ATD_PYTHON_PACKAGE_DIR}/${n}
    DEPENDS ${f} VERBATIM)
  list(APPEND ATD_PYTHON_COPIES ${ATD_PYTHON_PACKAGE_DIR}/${n})
endforeach()
add_custom_target(atdrive_python_files ALL DEPENDS ${ATD_PYTHON_COPIES})
add_dependencies(atdrive_python atdrive_python_files)

# Relative to the install prefix: lib/python3.X/dist-packages, on the interpreter's path for
# the prefix /usr/local on Debian (elsewhere set PYTHONPATH, or ATD_PYTHON_INSTALL_DIR).
set(ATD_PYTHON_INSTALL_DIR
    "lib/python${Python3_VERSION_MAJOR}.${Python3_VERSION_MINOR}/dist-packages"
    CACHE STRING "Where cmake --install puts the Python package atdrive (relative: to the prefix)")
install(TARGETS atdrive_python LIBRARY DESTINATION ${ATD_PYTHON_INSTALL_DIR}/atdrive
        COMPONENT python)
install(FILES ${ATD_PYTHON_FILES} DESTINATION ${ATD_PYTHON_INSTALL_DIR}/atdrive
        COMPONENT python)

if(ATD_BUILD_TESTS AND BUILD_TESTING)
  # The pytest suite, against the package of the build tree, the CLI of this build and the
  # scenarios of the source tree. In the sanitizer build (ATD_SANITIZE) the interpreter, which
  # is not instrumented, loads the AddressSanitizer and UBSan runtimes first (LD_PRELOAD), so
  # that the module and the library run instrumented under it. LeakSanitizer is off there:
  # the interpreter keeps much of its memory to the end by design, and every leak report would
  # have its frames; the leak checks are test_leak.py's (resident memory and tracemalloc over
  # 10,000 runs), with a small quarantine so that freed memory is reused.
  set(ATD_PYTEST_ENV
      "PYTHONPATH=${CMAKE_CURRENT_BINARY_DIR}"
      "ATD_CLI=$<TARGET_FILE:atdrive_cli>"
      "ATD_SOURCE_DIR=${PROJECT_SOURCE_DIR}"
      "PYTHONDONTWRITEBYTECODE=1")
  if(ATD_SANITIZE)
    execute_process(COMMAND ${CMAKE_C_COMPILER} -print-file-name=libasan.so
                    OUTPUT_VARIABLE ATD_LIBASAN OUTPUT_STRIP_TRAILING_WHITESPACE)
    execute_process(COMMAND ${CMAKE_C_COMPILER} -print-file-name=libubsan.so
                    OUTPUT_VARIABLE ATD_LIBUBSAN OUTPUT_STRIP_TRAILING_WHITESPACE)
    list(APPEND ATD_PYTEST_ENV "LD_PRELOAD=${ATD_LIBASAN}:${ATD_LIBUBSAN}"
         "ASAN_OPTIONS=detect_leaks=0:quarantine_size_mb=8"
         "UBSAN_OPTIONS=print_stacktrace=1" "ATD_PYTEST_SANITIZED=1")
  endif()
  add_test(NAME python_pytest
           COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider
                   ${CMAKE_CURRENT_SOURCE_DIR}/tests
           WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  set_tests_properties(python_pytest PROPERTIES ENVIRONMENT "${ATD_PYTEST_ENV}" TIMEOUT 900)
endif()
