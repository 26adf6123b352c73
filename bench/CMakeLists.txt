# Benchmarks (not tests): `cmake --build build --target bench && ./build/bench/atdrive-bench`.
# Section 6b times `atdrive fit`'s core (tools/converter_fit.c, with GSL).
add_executable(atdrive-bench bench.c ${PROJECT_SOURCE_DIR}/tools/converter_fit.c)
target_compile_options(atdrive-bench PRIVATE ${ATD_WARNINGS})
target_include_directories(atdrive-bench PRIVATE ${PROJECT_SOURCE_DIR}/src ${PROJECT_SOURCE_DIR}/tools)
target_link_libraries(atdrive-bench PRIVATE atdrive_writers atdrive_static PkgConfig::GSL)
target_compile_definitions(atdrive-bench PRIVATE ATD_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                           ATD_CLI="$<TARGET_FILE:atdrive_cli>")
add_dependencies(atdrive-bench atdrive_cli)
add_custom_target(bench COMMAND atdrive-bench DEPENDS atdrive-bench
                  WORKING_DIRECTORY ${PROJECT_BINARY_DIR} USES_TERMINAL)
# The benchmark's own check (not a timing): one short run of every part must complete and
# write its CSV.
add_test(NAME bench_smoke
         COMMAND atdrive-bench --repeat 1 --fixed-runs 2 --batch 4
                 --csv ${CMAKE_CURRENT_BINARY_DIR}/bench_smoke.csv)

# The cost of an FMU's co-simulation step against the native fixed-step mode (docs/fmu.md):
# `./build/bench/atdrive-bench-fmu`. The FMU's sources are compiled in.
file(GLOB ATD_BENCH_FMU_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/fmu/*.c)
add_executable(atdrive-bench-fmu bench_fmu.c ${ATD_BENCH_FMU_SOURCES})
target_compile_options(atdrive-bench-fmu PRIVATE ${ATD_WARNINGS})
target_include_directories(atdrive-bench-fmu PRIVATE ${PROJECT_SOURCE_DIR}/src)
target_include_directories(atdrive-bench-fmu SYSTEM PRIVATE ${PROJECT_SOURCE_DIR}/third_party/fmi)
target_link_libraries(atdrive-bench-fmu PRIVATE atdrive_static)
target_compile_definitions(atdrive-bench-fmu PRIVATE ATD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# One compile command per file for the static analysis (as atdrive_cli_commands_light): the
# FMU's sources are atdrive_fmu's.
set_target_properties(atdrive-bench-fmu PROPERTIES EXPORT_COMPILE_COMMANDS OFF)
add_test(NAME bench_fmu_smoke COMMAND atdrive-bench-fmu --seconds 0.5 --repeat 1)
