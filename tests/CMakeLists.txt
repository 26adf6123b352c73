# Every tests/unit/test_*.c is one test program; each is one CTest test.
file(GLOB ATD_UNIT_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/unit/test_*.c)
foreach(src ${ATD_UNIT_TESTS})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_compile_options(${name} PRIVATE ${ATD_WARNINGS})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/src ${CMAKE_CURRENT_SOURCE_DIR}
                             ${SUNDIALS_INCLUDE_DIR})
  target_link_libraries(${name} PRIVATE atdrive_static PkgConfig::LIBCONFIG)
  target_compile_definitions(${name} PRIVATE
    ATD_SOURCE_DIR="${PROJECT_SOURCE_DIR}" ATD_BINARY_DIR="${PROJECT_BINARY_DIR}"
    ATD_CLI="$<TARGET_FILE:atdrive_cli>")
  add_test(NAME ${name} COMMAND ${name})
  set_tests_properties(${name} PROPERTIES WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
endforeach()

# Command-line tests: shell scripts in tests/regression, given the CLI and the source tree.
file(GLOB ATD_CLI_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/regression/*.sh)
foreach(script ${ATD_CLI_TESTS})
  get_filename_component(name ${script} NAME_WE)
  add_test(NAME cli_${name}
           COMMAND sh ${script} $<TARGET_FILE:atdrive_cli> ${PROJECT_SOURCE_DIR}
                   ${CMAKE_CURRENT_BINARY_DIR}/cli_${name})
endforeach()
