# libFuzzer harnesses (ATD_FUZZ=ON with clang and ATD_SANITIZE=ON; scripts/fuzz.sh builds and
# runs them). Each links the instrumented static library and libFuzzer's driver.
foreach(name fuzz_scenario fuzz_params fuzz_cycle)
  add_executable(${name} ${name}.c)
  target_compile_options(${name} PRIVATE ${ATD_WARNINGS})
  target_link_libraries(${name} PRIVATE atdrive_writers atdrive_static)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  target_compile_definitions(${name} PRIVATE ATD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endforeach()

# The CLI's argument parsers: every tool source but the one with main().
file(GLOB ATD_FUZZ_CLI_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/tools/*.c)
list(REMOVE_ITEM ATD_FUZZ_CLI_SOURCES ${PROJECT_SOURCE_DIR}/tools/atdrive.c)
add_executable(fuzz_cli fuzz_cli.c ${ATD_FUZZ_CLI_SOURCES})
target_compile_options(fuzz_cli PRIVATE ${ATD_WARNINGS})
target_include_directories(fuzz_cli PRIVATE ${PROJECT_SOURCE_DIR}/tools ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(fuzz_cli PRIVATE atdrive_writers atdrive_static PkgConfig::GSL)
target_link_options(fuzz_cli PRIVATE -fsanitize=fuzzer)
target_compile_definitions(fuzz_cli PRIVATE ATD_SCENARIO_DIR="${PROJECT_SOURCE_DIR}/scenarios")

# Sequences of FMI calls on the FMU library's sources, compiled into the harness.
file(GLOB ATD_FUZZ_FMU_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/fmu/*.c)
add_executable(fuzz_fmi fuzz_fmi.c ${ATD_FUZZ_FMU_SOURCES})
target_compile_options(fuzz_fmi PRIVATE ${ATD_WARNINGS})
target_include_directories(fuzz_fmi PRIVATE ${PROJECT_SOURCE_DIR}/src)
target_include_directories(fuzz_fmi SYSTEM PRIVATE ${PROJECT_SOURCE_DIR}/third_party/fmi)
target_link_libraries(fuzz_fmi PRIVATE atdrive_static)
target_link_options(fuzz_fmi PRIVATE -fsanitize=fuzzer)
target_compile_definitions(fuzz_fmi PRIVATE ATD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
