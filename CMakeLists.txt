cmake_minimum_required(VERSION 3.20)
project(atdrive VERSION 0.1.0 LANGUAGES C
        DESCRIPTION "Physical automatic-transmission driveline simulation")

set(CMAKE_C_STANDARD 11)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
set(CMAKE_C_VISIBILITY_PRESET hidden)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(ATD_WERROR "Treat warnings as errors" OFF)
option(ATD_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(ATD_BUILD_TESTS "Build the test suite" ON)
option(ATD_FUZZ "Build the libFuzzer harnesses of fuzz/ (clang; use with ATD_SANITIZE)" OFF)

include(GNUInstallDirs)
include(CTest)

set(ATD_WARNINGS -Wall -Wextra -Wpedantic -Wshadow -Wstrict-prototypes -Wmissing-prototypes
    -Wformat=2 -Wcast-qual -Wundef -Wvla -Wpointer-arith -Wwrite-strings -Wold-style-definition)
if(ATD_WERROR)
  list(APPEND ATD_WARNINGS -Werror)
endif()
if(ATD_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()
if(ATD_FUZZ)
  if(NOT CMAKE_C_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "ATD_FUZZ needs clang (libFuzzer): configure with CC=clang")
  endif()
  # Coverage feedback for libFuzzer in everything built here; the harnesses add the driver.
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()

# Dependencies: Debian's SUNDIALS (CVODE), libconfig, PLplot, libmatio, GSL.
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBCONFIG REQUIRED IMPORTED_TARGET libconfig)
pkg_check_modules(PLPLOT REQUIRED IMPORTED_TARGET plplot)
pkg_check_modules(MATIO REQUIRED IMPORTED_TARGET matio)
find_path(SUNDIALS_INCLUDE_DIR cvode/cvode.h REQUIRED)
foreach(lib cvode nvecserial sunmatrixdense sunlinsoldense)
  find_library(SUNDIALS_${lib}_LIBRARY NAMES sundials_${lib} REQUIRED)
  list(APPEND SUNDIALS_LIBRARIES ${SUNDIALS_${lib}_LIBRARY})
endforeach()
find_library(MATH_LIBRARY m)
# GSL (Debian libgsl-dev): `atdrive fit`'s bounded nonlinear least squares (multifit_nlinear)
# and its SVD; linked by the command-line tool and the benchmark only, not by libatdrive.
pkg_check_modules(GSL IMPORTED_TARGET gsl)
if(NOT GSL_FOUND)
  message(FATAL_ERROR "GSL not found (pkg-config gsl): atdrive fit needs its multifit_nlinear. "
          "Install Debian's libgsl-dev (sh scripts/install-deps.sh does).")
endif()

# The library: core, components, solver, model and the readers of input files (io). The
# result writers (src/writers: CSV, MAT, figures, the HTML report) are not part of it: they
# are a static library of their own for the command-line tool, the tests and the benchmarks,
# so that libatdrive links neither PLplot nor matio (docs/architecture.md).
file(GLOB ATD_LIB_SOURCES CONFIGURE_DEPENDS
     src/core/*.c src/components/*.c src/model/*.c src/solver/*.c src/io/*.c)
file(GLOB ATD_WRITER_SOURCES CONFIGURE_DEPENDS src/writers/*.c)

# One object library compiled once, linked into the static and the shared library.
add_library(atdrive_obj OBJECT ${ATD_LIB_SOURCES})
target_compile_options(atdrive_obj PRIVATE ${ATD_WARNINGS})
target_compile_definitions(atdrive_obj PRIVATE ATD_BUILDING_LIBRARY)
target_include_directories(atdrive_obj
  PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
         $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src ${SUNDIALS_INCLUDE_DIR})
target_link_libraries(atdrive_obj PRIVATE PkgConfig::LIBCONFIG)

set(ATD_PRIVATE_LIBS PkgConfig::LIBCONFIG ${SUNDIALS_LIBRARIES} ${MATH_LIBRARY})

# Batch runs (src/model/batch.c) spread their variants over the cores with OpenMP when the
# compiler has it; without it they run one after the other.
find_package(OpenMP COMPONENTS C)
set(ATD_PC_OPENMP_LIBS "")
if(OpenMP_C_FOUND)
  target_link_libraries(atdrive_obj PRIVATE OpenMP::OpenMP_C)
  list(APPEND ATD_PRIVATE_LIBS OpenMP::OpenMP_C)
  foreach(lib ${OpenMP_C_LIB_NAMES})
    string(APPEND ATD_PC_OPENMP_LIBS " -l${lib}")
  endforeach()
endif()

add_library(atdrive_static STATIC $<TARGET_OBJECTS:atdrive_obj>)
# The same archive for the FMU's shared library, which links its members statically
# (atdrive_fmu below): its link dependencies are SUNDIALS' static archives, not libconfig or
# OpenMP, which the members it calls do not use.
add_library(atdrive_static_members STATIC $<TARGET_OBJECTS:atdrive_obj>)
set_target_properties(atdrive_static_members PROPERTIES OUTPUT_NAME atdrive_fmu_members)
target_include_directories(atdrive_static_members PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
set_target_properties(atdrive_static PROPERTIES OUTPUT_NAME atdrive EXPORT_NAME atdrive_static)
add_library(atdrive_shared SHARED $<TARGET_OBJECTS:atdrive_obj>)
set_target_properties(atdrive_shared PROPERTIES OUTPUT_NAME atdrive EXPORT_NAME atdrive
  VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR})
foreach(t atdrive_static atdrive_shared)
  target_include_directories(${t} PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
endforeach()
target_link_libraries(atdrive_static PUBLIC $<BUILD_INTERFACE:${ATD_PRIVATE_LIBS}>
  $<INSTALL_INTERFACE:${SUNDIALS_LIBRARIES};${MATH_LIBRARY};config;${OpenMP_C_LIBRARIES}>)
target_link_libraries(atdrive_shared PRIVATE ${ATD_PRIVATE_LIBS})
add_library(atdrive::atdrive ALIAS atdrive_shared)
add_library(atdrive::atdrive_static ALIAS atdrive_static)

# The result writers, for the tools, tests and benchmarks (not installed). The archive
# atdrive_writers_lib carries no link dependency of its own: a program that links it gets
# only the members it calls. atdrive_writers is the archive with PLplot and matio, which the
# figure (plot.c) and MAT (matfile.c, matstream.c, report.c) members call.
# The shortest double formatter (src/writers/fmtdouble.c) takes its power-of-five tables
# from a header that a generator computes exactly at build time.
add_executable(atd_fmtdouble_tables src/writers/gen/fmtdouble_tables.c)
target_compile_options(atd_fmtdouble_tables PRIVATE ${ATD_WARNINGS})
add_custom_command(OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/generated/fmtdouble_tables.h
  COMMAND ${CMAKE_COMMAND} -E make_directory ${CMAKE_CURRENT_BINARY_DIR}/generated
  COMMAND atd_fmtdouble_tables ${CMAKE_CURRENT_BINARY_DIR}/generated/fmtdouble_tables.h
  DEPENDS atd_fmtdouble_tables VERBATIM)
add_library(atdrive_writers_lib STATIC ${ATD_WRITER_SOURCES}
            ${CMAKE_CURRENT_BINARY_DIR}/generated/fmtdouble_tables.h)
target_include_directories(atdrive_writers_lib PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)
target_compile_options(atdrive_writers_lib PRIVATE ${ATD_WARNINGS})
target_include_directories(atdrive_writers_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_include_directories(atdrive_writers_lib SYSTEM PRIVATE
  $<TARGET_PROPERTY:PkgConfig::PLPLOT,INTERFACE_INCLUDE_DIRECTORIES>
  $<TARGET_PROPERTY:PkgConfig::MATIO,INTERFACE_INCLUDE_DIRECTORIES>)
target_compile_options(atdrive_writers_lib PRIVATE
  $<TARGET_PROPERTY:PkgConfig::PLPLOT,INTERFACE_COMPILE_OPTIONS>
  $<TARGET_PROPERTY:PkgConfig::MATIO,INTERFACE_COMPILE_OPTIONS>)
# The CSV writer formats and writes a long output on a thread of its own (src/writers/csv.c).
set(THREADS_PREFER_PTHREAD_FLAG ON)
find_package(Threads REQUIRED)
target_link_libraries(atdrive_writers_lib PUBLIC atdrive_static Threads::Threads)
add_library(atdrive_writers INTERFACE)
target_link_libraries(atdrive_writers INTERFACE atdrive_writers_lib PkgConfig::PLPLOT
                      PkgConfig::MATIO)

# The command-line tool is two executables (docs/architecture.md#executables), built from
# the commands in tools/:
# - atdrive (target atdrive_cli, installed in bin/): run, map and check with CSV, and the
#   help; it links neither PLplot nor matio, so that these commands do not load them (about
#   50 shared libraries, docs/performance.md#start-up). Its commands are compiled with
#   ATD_CLI_LIGHT, which leaves out paper, plot and the MAT writing of run and map: atdrive
#   hands those to atdrive-full with execv() before a command starts.
# - atdrive-full (target atdrive_full, installed in libexec/atdrive/, beside atdrive in the
#   build tree): every command, with PLplot and matio.
file(GLOB ATD_CLI_SOURCES CONFIGURE_DEPENDS tools/*.c)
list(REMOVE_ITEM ATD_CLI_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/tools/atdrive.c)
set(ATD_CLI_LIGHT_SOURCES ${ATD_CLI_SOURCES})
list(FILTER ATD_CLI_LIGHT_SOURCES EXCLUDE REGEX "/tools/(paper_[a-z]+|cycle_figures|cmd_plot|cmd_sweep|sweep_[a-z]+|cmd_fmu|cmd_fit|converter_fit)\\.c$")
# atdrive sweep runs over MPI ranks when CMake finds MPI (Debian: libopenmpi-dev); without it
# the command runs on one machine. Only atdrive-full (which runs `sweep`) links it.
find_package(MPI COMPONENTS C)
# `atdrive fmu` writes the FMU archive with libzip (Debian libzip-dev); without it the command
# is built to say so. It runs in atdrive-full only, so that atdrive does not load libzip.
pkg_check_modules(LIBZIP IMPORTED_TARGET libzip)
if(NOT LIBZIP_FOUND)
  message(STATUS "libzip not found (pkg-config libzip): `atdrive fmu` is left out")
endif()
# `atdrive paper` finds the paper's scenario files in the source tree it was built from;
# installed, it runs as libexec/atdrive/atdrive-full, and ATD_SCENARIO_DIR_FROM_EXE is the
# installed scenario folder relative to that executable's folder.
file(RELATIVE_PATH ATD_SCENARIO_DIR_FROM_EXE "${CMAKE_INSTALL_FULL_LIBEXECDIR}/atdrive"
     "${CMAKE_INSTALL_FULL_DATADIR}/atdrive/scenarios")
# `atdrive cycle` runs in both executables: the installed cycle folder relative to each.
file(RELATIVE_PATH ATD_CYCLE_DIR_FROM_FULL "${CMAKE_INSTALL_FULL_LIBEXECDIR}/atdrive"
     "${CMAKE_INSTALL_FULL_DATADIR}/atdrive/cycles")
file(RELATIVE_PATH ATD_CYCLE_DIR_FROM_LIGHT "${CMAKE_INSTALL_FULL_BINDIR}"
     "${CMAKE_INSTALL_FULL_DATADIR}/atdrive/cycles")
foreach(variant full light)
  if(variant STREQUAL "full")
    set(target atdrive_cli_commands)
    add_library(${target} STATIC ${ATD_CLI_SOURCES})
  else()
    set(target atdrive_cli_commands_light)
    add_library(${target} STATIC ${ATD_CLI_LIGHT_SOURCES})
    target_compile_definitions(${target} PRIVATE ATD_CLI_LIGHT)
    # One compile command per file for the static analysis (scripts/static-analysis.sh):
    # clang-tidy analyses every entry of a file in one process, and its analyzer then reports
    # va_list states across the two. The light variant differs only by the MAT writing left out.
    set_target_properties(${target} PROPERTIES EXPORT_COMPILE_COMMANDS OFF)
  endif()
  target_compile_options(${target} PRIVATE ${ATD_WARNINGS})
  if(variant STREQUAL "full" AND MPI_C_FOUND)
    target_link_libraries(${target} PUBLIC MPI::MPI_C)
    set_property(SOURCE ${CMAKE_CURRENT_SOURCE_DIR}/tools/sweep_mpi.c TARGET_DIRECTORY ${target}
                 APPEND PROPERTY COMPILE_DEFINITIONS ATD_HAVE_MPI)
  endif()
  target_include_directories(${target} PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/tools
                             PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
  target_link_libraries(${target} PUBLIC atdrive_writers_lib atdrive_static)
  # GSL (fit, the sweep designs) only in atdrive-full: loading libgsl and libgslcblas cost
  # every command of atdrive 0.8 ms of processor time at its start.
  if(variant STREQUAL "full")
    target_link_libraries(${target} PUBLIC PkgConfig::GSL)
  endif()
  target_compile_definitions(${target} PRIVATE ATD_FMU_LIBRARY_NAME="atdrive_fmu.so")
  if(variant STREQUAL "full" AND LIBZIP_FOUND)
    target_link_libraries(${target} PUBLIC PkgConfig::LIBZIP)
    target_compile_definitions(${target} PRIVATE ATD_HAVE_LIBZIP)
  endif()
  target_compile_definitions(${target} PRIVATE
    ATD_SCENARIO_DIR="${PROJECT_SOURCE_DIR}/scenarios"
    ATD_SCENARIO_DIR_FROM_EXE="${ATD_SCENARIO_DIR_FROM_EXE}"
    ATD_CYCLE_DIR="${PROJECT_SOURCE_DIR}/cycles"
    ATD_CYCLE_DIR_FROM_FULL="${ATD_CYCLE_DIR_FROM_FULL}"
    ATD_CYCLE_DIR_FROM_LIGHT="${ATD_CYCLE_DIR_FROM_LIGHT}")
endforeach()

# Where atdrive finds atdrive-full once installed: this path relative to its own directory.
file(RELATIVE_PATH ATD_LIBEXEC_REL "${CMAKE_INSTALL_FULL_BINDIR}"
     "${CMAKE_INSTALL_FULL_LIBEXECDIR}/atdrive")
add_executable(atdrive_cli tools/atdrive.c)
set_target_properties(atdrive_cli PROPERTIES OUTPUT_NAME atdrive)
target_compile_options(atdrive_cli PRIVATE ${ATD_WARNINGS})
target_compile_definitions(atdrive_cli PRIVATE ATD_CLI_LIGHT
  ATD_FULL_TOOL_NAME="atdrive-full" ATD_LIBEXEC_REL="${ATD_LIBEXEC_REL}")
target_include_directories(atdrive_cli PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(atdrive_cli PRIVATE atdrive_cli_commands_light atdrive_writers_lib
                      atdrive_static)
add_executable(atdrive_full tools/atdrive.c)
set_target_properties(atdrive_full PROPERTIES OUTPUT_NAME atdrive-full)
target_compile_options(atdrive_full PRIVATE ${ATD_WARNINGS})
target_include_directories(atdrive_full PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(atdrive_full PRIVATE atdrive_cli_commands atdrive_writers atdrive_static)
# atdrive hands over to the atdrive-full of its own build, which exports FMUs with the
# atdrive_fmu.so beside it.
add_dependencies(atdrive_cli atdrive_full)
add_dependencies(atdrive_full atdrive_fmu)

# The shared library of the FMUs that `atdrive fmu` exports (src/fmu, docs/fmu.md): the FMI 2.0
# and 3.0 entry points over the library's model interface. It carries libatdrive (the members
# it calls, from the static archive) and SUNDIALS (Debian's static archives, compiled as
# position-independent code) inside, so that it needs only libc and libm; only the fmi2* and
# fmi3* functions are exported.
foreach(lib cvode nvecserial sunmatrixdense sunlinsoldense)
  find_library(SUNDIALS_${lib}_STATIC NAMES libsundials_${lib}.a)
  list(APPEND SUNDIALS_STATIC_LIBRARIES ${SUNDIALS_${lib}_STATIC})
endforeach()
file(GLOB ATD_FMU_SOURCES CONFIGURE_DEPENDS src/fmu/*.c)
add_library(atdrive_fmu MODULE ${ATD_FMU_SOURCES})
set_target_properties(atdrive_fmu PROPERTIES PREFIX "" OUTPUT_NAME atdrive_fmu)
target_compile_options(atdrive_fmu PRIVATE ${ATD_WARNINGS})
target_include_directories(atdrive_fmu PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_include_directories(atdrive_fmu SYSTEM PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/third_party/fmi)
target_link_libraries(atdrive_fmu PRIVATE atdrive_static_members ${SUNDIALS_STATIC_LIBRARIES}
                      ${MATH_LIBRARY})
target_link_options(atdrive_fmu PRIVATE -Wl,--exclude-libs,ALL)
if(NOT ATD_SANITIZE AND NOT ATD_FUZZ)
  # Every symbol resolved at link time: the library needs nothing but libc and libm (the
  # instrumented builds resolve their runtimes' symbols from the program that loads it).
  target_link_options(atdrive_fmu PRIVATE -Wl,--no-undefined -Wl,-z,defs)
endif()

# The Python binding (python/, docs/python.md): built when Debian's python3-dev and
# python3-numpy are there; ATD_PYTHON=OFF leaves it out. Set Python3_EXECUTABLE to choose the
# interpreter (the project's tests use /usr/bin/python3).
if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python3_EXECUTABLE /usr/bin/python3)
endif()
find_package(Python3 COMPONENTS Interpreter Development.Module NumPy)
if(Python3_NumPy_FOUND AND Python3_Development.Module_FOUND)
  set(ATD_PYTHON_DEFAULT ON)
else()
  set(ATD_PYTHON_DEFAULT OFF)
endif()
option(ATD_PYTHON "Build the Python binding (python/)" ${ATD_PYTHON_DEFAULT})
if(ATD_PYTHON)
  if(NOT Python3_NumPy_FOUND OR NOT Python3_Development.Module_FOUND)
    message(FATAL_ERROR "ATD_PYTHON needs Python 3 with its headers and NumPy: install "
            "Debian's python3-dev and python3-numpy (sh scripts/install-deps.sh does)")
  endif()
  add_subdirectory(python)
endif()

if(ATD_FUZZ)
  add_subdirectory(fuzz)
endif()
if(ATD_BUILD_TESTS AND BUILD_TESTING)
  add_subdirectory(tests)
  add_subdirectory(bench)
  # The figure test decodes the PNGs it checks with libpng.
  pkg_check_modules(LIBPNG REQUIRED IMPORTED_TARGET libpng)
  if(TARGET test_paper)
    target_link_libraries(test_paper PRIVATE PkgConfig::LIBPNG)
  endif()
endif()

# Installation: library, headers, CMake package, pkg-config file.
install(TARGETS atdrive_static atdrive_shared EXPORT atdriveTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(TARGETS atdrive_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(TARGETS atdrive_full RUNTIME DESTINATION ${CMAKE_INSTALL_LIBEXECDIR}/atdrive)
install(TARGETS atdrive_fmu LIBRARY DESTINATION ${CMAKE_INSTALL_LIBEXECDIR}/atdrive)
install(DIRECTORY include/atdrive DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY params scenarios cycles DESTINATION ${CMAKE_INSTALL_DATADIR}/atdrive)
include(CMakePackageConfigHelpers)
install(EXPORT atdriveTargets NAMESPACE atdrive:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/atdrive)
configure_package_config_file(cmake/atdriveConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/atdriveConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/atdrive)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/atdriveConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/atdriveConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/atdriveConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/atdrive)
# The .pc file locates the prefix relative to itself, so an installed tree can be moved.
file(RELATIVE_PATH ATD_PC_PREFIX_REL "/${CMAKE_INSTALL_LIBDIR}/pkgconfig" "/")
string(REGEX REPLACE "/$" "" ATD_PC_PREFIX_REL "${ATD_PC_PREFIX_REL}")
configure_file(cmake/atdrive.pc.in ${CMAKE_CURRENT_BINARY_DIR}/atdrive.pc @ONLY)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/atdrive.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)
