cmake_minimum_required(VERSION 3.25)
project(axyb VERSION 0.2.0 LANGUAGES C CXX)

# The tree's build policy: C11 outside libaxyb, C++17 inside it. Everything here is scoped to
# this project's directories and targets, so a project that embeds axyb (add_subdirectory)
# keeps its own flags: warnings are set per target (cmake/AxybWarnings.cmake), -Werror only
# with AXYB_WERROR=ON, _GNU_SOURCE only in the folders whose code needs it; only the sanitizer
# and fuzz modes below instrument this whole tree (never the embedder's).
set(CMAKE_C_STANDARD 11)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(PROJECT_IS_TOP_LEVEL)
  set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
  if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
    set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
  endif()
endif()
list(APPEND CMAKE_MODULE_PATH ${PROJECT_SOURCE_DIR}/cmake)
include(GNUInstallDirs)
include(AxybLibrary)

# The parts. libaxyb (and its formats) always; the rest is on by default when axyb is the
# top-level project, off when it is embedded.
option(AXYB_BUILD_DAEMON "Build axybd (needs LCM, jansson, inih)" ${PROJECT_IS_TOP_LEVEL})
option(AXYB_BUILD_TOOLS
       "Build axyb-solve, the simulators, the bridge, watch, study, the benchmarks (needs LCM)"
       ${PROJECT_IS_TOP_LEVEL})
option(AXYB_BUILD_TESTS
       "Build the tests (cmocka; the tests of the tools and the daemon need both of them too)"
       ${PROJECT_IS_TOP_LEVEL})
option(AXYB_BUILD_SHARED "Build libaxyb.so and libaxyb_formats.so besides the static libraries"
       ON)
option(AXYB_BUILD_PYTHON "Build the Python module axyb (pybind11-dev, python3-dev, python3-numpy)"
       ${PROJECT_IS_TOP_LEVEL})
option(AXYB_WERROR "Treat warnings as errors (tools/check sets it)" OFF)
option(AXYB_SANITIZE "Build everything with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
option(AXYB_FUZZ "Build the libFuzzer targets (needs clang)" OFF)
option(AXYB_COMPRESS_DEBUG "Compress the debug sections of objects and programs (-gz)" OFF)

# Every in-tree program and test links the static libaxyb, and Eigen's template names make its
# debug information large: uncompressed, build/ holds 6-7 GB, the sanitizer build more. -gz
# (zlib, standard ELF SHF_COMPRESSED sections; gdb, valgrind and the sanitizers' symbolizers read
# them) cuts that to about a quarter, which is what lets tools/check fit a small CI disk. Off by
# default: dwz, which Debian's debhelper runs on packaged debug information, refuses compressed
# sections.
if(AXYB_COMPRESS_DEBUG)
  include(CheckCCompilerFlag)
  include(CheckLinkerFlag)
  check_c_compiler_flag(-gz AXYB_HAVE_GZ)
  check_linker_flag(C -gz AXYB_HAVE_GZ_LINK)
  if(NOT AXYB_HAVE_GZ OR NOT AXYB_HAVE_GZ_LINK)
    message(FATAL_ERROR "AXYB_COMPRESS_DEBUG=ON: ${CMAKE_C_COMPILER} or its linker does not "
                        "accept -gz (zlib-compressed debug sections); configure without it")
  endif()
  add_compile_options(-gz)
  add_link_options(-gz)
endif()

if(AXYB_FUZZ)
  # libFuzzer instrumentation for everything; fuzz targets link -fsanitize=fuzzer themselves.
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=all
                      -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
  add_custom_target(axyb_fuzz)
elseif(AXYB_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
  # A Debug build at -O1, as the sanitizers' documentation advises: at -O0 every instantiated
  # Eigen template keeps its own UBSan check data (a program linking libaxyb.a was 186 MB,
  # mostly .data and its relocations, 7.7 GB for the tree); -O1 inlines most of them away and
  # halves the objects, and the tests run faster. Assertions stay on (no NDEBUG).
  add_compile_options($<$<CONFIG:Debug>:-O1>)
endif()

# Dependencies: Eigen for libaxyb; jansson and inih for the formats; LCM for the daemon and the
# tools; cmocka for the tests. A part whose dependency is missing stops the configuration with
# the Debian package to install, or the option that leaves the part out.
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(PkgConfig REQUIRED)
# Debian's interpreter (python3-numpy, python3-pytest; the python/ module is built for it) rather
# than the first python3 on PATH, which may be another one (pyenv); -DPython3_EXECUTABLE= overrides.
if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python3_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "Python 3 interpreter")
endif()
pkg_check_modules(JANSSON IMPORTED_TARGET jansson)
pkg_check_modules(INIH IMPORTED_TARGET inih)
if(JANSSON_FOUND AND INIH_FOUND)
  set(AXYB_HAVE_FORMATS ON)
else()
  set(AXYB_HAVE_FORMATS OFF)
  message(STATUS "axyb: no jansson or inih (Debian libjansson-dev libinih-dev): libaxyb is "
                 "built without axyb_formats")
endif()
# axyb_require(VARS v... MESSAGE text...): stop with the text unless every v is true.
function(axyb_require)
  cmake_parse_arguments(R "" "" "VARS;MESSAGE" ${ARGN})
  foreach(v IN LISTS R_VARS)
    if(NOT ${v})
      list(JOIN R_MESSAGE "" text)
      message(FATAL_ERROR "axyb: ${text}")
    endif()
  endforeach()
endfunction()
if(AXYB_BUILD_DAEMON OR AXYB_BUILD_TOOLS)
  axyb_require(VARS AXYB_HAVE_FORMATS
               MESSAGE "the daemon and the tools need jansson and inih (Debian libjansson-dev "
                       "libinih-dev), or -DAXYB_BUILD_DAEMON=OFF -DAXYB_BUILD_TOOLS=OFF")
  # Debian's LCM 1.3.1 ships no CMake package: pkg-config for the library, lcm-gen for bindings.
  pkg_check_modules(LCM IMPORTED_TARGET lcm)
  find_program(LCM_GEN lcm-gen)
  axyb_require(VARS LCM_FOUND LCM_GEN
               MESSAGE "the daemon and the tools need LCM (Debian liblcm-dev liblcm-bin), or "
                       "-DAXYB_BUILD_DAEMON=OFF -DAXYB_BUILD_TOOLS=OFF")
  pkg_check_modules(SODIUM IMPORTED_TARGET libsodium)
  axyb_require(VARS SODIUM_FOUND
               MESSAGE "the daemon and the tools need libsodium (Debian libsodium-dev), or "
                       "-DAXYB_BUILD_DAEMON=OFF -DAXYB_BUILD_TOOLS=OFF")
  find_package(Java 17 COMPONENTS Development)
  if(NOT Java_FOUND)
    message(STATUS "axyb: no javac 17 (Debian openjdk-17-jdk-headless): no lcm-spy jar of the "
                   "LCM types, no Java decode test")
  endif()
endif()
if(AXYB_BUILD_TESTS)
  find_library(CMOCKA_LIBRARY cmocka)
  find_path(CMOCKA_INCLUDE_DIR cmocka.h)
  axyb_require(VARS CMOCKA_LIBRARY CMOCKA_INCLUDE_DIR
               MESSAGE "the tests need cmocka (Debian libcmocka-dev), or -DAXYB_BUILD_TESTS=OFF")
  find_package(Python3 COMPONENTS Interpreter)
  if(NOT Python3_Interpreter_FOUND)
    message(STATUS "axyb: no python3: no Python decode test")
  endif()
endif()

if(AXYB_BUILD_TESTS)
  enable_testing()
endif()

# axyb_add_test(NAME n SOURCES s... [LIBS l...] [LABELS l...] [TIMEOUT secs])
# A cmocka program run by CTest. Tests run from the build tree; AXYB_SOURCE_DIR and
# AXYB_BINARY_DIR tell them where data and built tools are.
function(axyb_add_test)
  cmake_parse_arguments(T "" "NAME;TIMEOUT" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${T_NAME} ${T_SOURCES})
  target_include_directories(${T_NAME} PRIVATE ${CMOCKA_INCLUDE_DIR} ${PROJECT_SOURCE_DIR}/tests)
  target_link_libraries(${T_NAME} PRIVATE ${T_LIBS} ${CMOCKA_LIBRARY})
  target_compile_definitions(${T_NAME} PRIVATE AXYB_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                               AXYB_BINARY_DIR="${PROJECT_BINARY_DIR}")
  add_test(NAME ${T_NAME} COMMAND ${T_NAME})
  if(NOT T_TIMEOUT)
    set(T_TIMEOUT 300)
  endif()
  set_tests_properties(${T_NAME} PROPERTIES TIMEOUT ${T_TIMEOUT} LABELS "${T_LABELS}"
                       ENVIRONMENT "CMOCKA_MESSAGE_OUTPUT=stdout")
endfunction()

# axyb_add_fuzzer(NAME n SOURCES s... [LIBS l...]): a libFuzzer target, built only with
# -DAXYB_FUZZ=ON (clang). Binaries land in <build>/fuzz/; seeds in tests/fuzz/corpus/<n>/.
function(axyb_add_fuzzer)
  if(NOT AXYB_FUZZ)
    return()
  endif()
  cmake_parse_arguments(F "" "NAME" "SOURCES;LIBS" ${ARGN})
  add_executable(${F_NAME} ${F_SOURCES})
  target_link_libraries(${F_NAME} PRIVATE ${F_LIBS})
  target_link_options(${F_NAME} PRIVATE -fsanitize=fuzzer)
  # LLVMFuzzerTestOneInput is declared by no header: libFuzzer looks it up by name.
  set_property(TARGET ${F_NAME} PROPERTY AXYB_WARNINGS_OFF -Wmissing-prototypes)
  set_target_properties(${F_NAME} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/fuzz)
  add_dependencies(axyb_fuzz ${F_NAME})
endfunction()

add_subdirectory(libaxyb)
if(AXYB_BUILD_DAEMON OR AXYB_BUILD_TOOLS)
  add_subdirectory(lcmtypes)
  add_subdirectory(drivers)
endif()
if(AXYB_BUILD_DAEMON)
  add_subdirectory(daemon)
else()
  message(STATUS "axyb: AXYB_BUILD_DAEMON=OFF: no axybd")
endif()
if(AXYB_BUILD_TOOLS)
  add_subdirectory(tools)
  add_subdirectory(bench)
else()
  message(STATUS "axyb: AXYB_BUILD_TOOLS=OFF: no tools, simulators or benchmarks")
endif()
if(AXYB_BUILD_TESTS)
  add_subdirectory(tests)
else()
  message(STATUS "axyb: AXYB_BUILD_TESTS=OFF: no tests")
endif()

# The Python module (python/): built when pybind11, Python 3's headers and NumPy are found; its
# CMakeLists.txt says at configure time what is missing otherwise.
if(AXYB_BUILD_PYTHON)
  add_subdirectory(python)
else()
  message(STATUS "Python module: off (AXYB_BUILD_PYTHON=OFF)")
endif()

# Last, once every target exists: the warning flags per target, the install tree's CMake package
# and pkg-config files, the Debian package.
include(AxybWarnings)
axyb_apply_warnings(${PROJECT_SOURCE_DIR})
include(AxybInstall)
if(PROJECT_IS_TOP_LEVEL)
  include(AxybPackage)
endif()
