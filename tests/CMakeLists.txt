# Every tests/unit/test_*.c is one test program; each is one CTest test.
file(GLOB ATD_UNIT_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/unit/test_*.c)
foreach(src ${ATD_UNIT_TESTS})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_compile_options(${name} PRIVATE ${ATD_WARNINGS})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/src ${CMAKE_CURRENT_SOURCE_DIR}
                             ${SUNDIALS_INCLUDE_DIR})
  target_link_libraries(${name} PRIVATE atdrive_writers atdrive_static PkgConfig::LIBCONFIG)
  target_compile_definitions(${name} PRIVATE
    ATD_SOURCE_DIR="${PROJECT_SOURCE_DIR}" ATD_BINARY_DIR="${PROJECT_BINARY_DIR}"
    ATD_CLI="$<TARGET_FILE:atdrive_cli>")
  if(NOT name STREQUAL "test_random_driving")
    add_test(NAME ${name} COMMAND ${name})
    set_tests_properties(${name} PROPERTIES WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  endif()
endforeach()

# The sweep's designs and Sobol estimators are the tool's own code (tools/sweep_design.c, GSL).
target_sources(test_sweep_design PRIVATE ${PROJECT_SOURCE_DIR}/tools/sweep_design.c)
target_include_directories(test_sweep_design PRIVATE ${PROJECT_SOURCE_DIR}/tools)
target_link_libraries(test_sweep_design PRIVATE PkgConfig::GSL)

# The randomized driving campaign: 500 random scenarios of seed 1 with each solver (CVODE,
# the fixed-step mode with events located and at the grid). Under the sanitizers, which run
# about four times slower, the first 100 of the same scenarios. A failure writes its scenario
# to random-failures/ in the test's working directory, to keep as a regression scenario.
if(ATD_SANITIZE)
  set(ATD_RANDOM_COUNT 100)
else()
  set(ATD_RANDOM_COUNT 500)
endif()
# One CTest test per solver, so that they run side by side.
file(MAKE_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/random-failures)
foreach(solver cvode located grid)
  add_test(NAME test_random_driving_${solver}
           COMMAND test_random_driving --seed 1 --count ${ATD_RANDOM_COUNT} --solver ${solver}
                   --quiet --failures ${CMAKE_CURRENT_BINARY_DIR}/random-failures)
  set_tests_properties(test_random_driving_${solver} PROPERTIES
                       WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR} TIMEOUT 1500)
endforeach()

# test_fmu exports FMUs with the command-line tool, unzips them with libzip and loads their
# shared library.
target_include_directories(test_fmu SYSTEM PRIVATE ${PROJECT_SOURCE_DIR}/third_party/fmi)
target_link_libraries(test_fmu PRIVATE ${CMAKE_DL_LIBS})
if(LIBZIP_FOUND)
  target_link_libraries(test_fmu PRIVATE PkgConfig::LIBZIP)
  target_compile_definitions(test_fmu PRIVATE ATD_HAVE_LIBZIP)
endif()
add_dependencies(test_fmu atdrive_cli atdrive_fmu)
set_tests_properties(test_fmu PROPERTIES TIMEOUT 600)

# test_noalloc counts every allocation the library's code makes (see the file).
target_link_options(test_noalloc PRIVATE -Wl,--wrap=malloc -Wl,--wrap=calloc
                    -Wl,--wrap=realloc)

# test_mat_limit gives the .mat stream a small row limit of its own (see the file).
target_link_options(test_mat_limit PRIVATE -Wl,--wrap=atd_mat_max_rows)

# Command-line tests: shell scripts in tests/regression, given the CLI and the source tree.
file(GLOB ATD_CLI_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/regression/*.sh)
foreach(script ${ATD_CLI_TESTS})
  get_filename_component(name ${script} NAME_WE)
  add_test(NAME cli_${name}
           COMMAND sh ${script} $<TARGET_FILE:atdrive_cli> ${PROJECT_SOURCE_DIR}
                   ${CMAKE_CURRENT_BINARY_DIR}/cli_${name})
endforeach()

# Valgrind memcheck of the paper scenarios. Not in a sanitizer build: valgrind cannot run
# AddressSanitizer binaries, and that build checks the same by itself.
if(NOT ATD_SANITIZE)
  add_test(NAME memcheck_paper
           COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/memcheck.sh $<TARGET_FILE:atdrive_cli>
                   ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/memcheck_paper)
endif()

# In the sanitizer build every test (and every CLI it starts) runs with LeakSanitizer's
# suppressions for the third-party leaks listed in lsan.supp, and UBSan prints a stack.
if(ATD_SANITIZE)
  get_property(atd_all_tests DIRECTORY PROPERTY TESTS)
  set_tests_properties(${atd_all_tests} PROPERTIES ENVIRONMENT
    "LSAN_OPTIONS=suppressions=${CMAKE_CURRENT_SOURCE_DIR}/lsan.supp:print_suppressions=0;UBSAN_OPTIONS=print_stacktrace=1")
endif()
