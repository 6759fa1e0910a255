cmake_minimum_required(VERSION 3.25)
project(stun_studio VERSION 0.1.0 LANGUAGES C CXX)

# Layers (docs/architecture.md "Layers"): core (no Qt) <- ui (Qt) <- app. Each
# core module is its own library with explicit links so a Qt include in core
# fails to build.

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(STUN_SANITIZE "Build with AddressSanitizer and UBSan" OFF)
option(STUN_BUILD_TESTS "Build the test suite" ON)

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
endif()

add_compile_options(-Wall -Wextra)
if(STUN_SANITIZE)
  # Undefined behaviour stops the program, so a test that meets it fails.
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined
                      -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/cmake")
include(StunHelpers)

# Third-party libraries, all from Debian 12 packages (scripts/setup.sh).
# Any LibTorch: Debian's by default, another (a CUDA build) through Torch_DIR or
# CMAKE_PREFIX_PATH (docs/getting-started.md, "Building against another LibTorch").
find_package(Torch REQUIRED)
message(STATUS "LibTorch ${Torch_VERSION} from ${Torch_DIR}")
find_package(OpenMP REQUIRED)
# The evaluation engine's products go straight to BLAS (cblas_sgemm); on
# Debian libblas.so.3 is OpenBLAS once setup.sh has made it the alternative.
find_package(BLAS REQUIRED)
# The BLAS as the libraries link it: as usual, except into a target whose
# STUN_LAZY_BLAS property is on (the light `stun`), which loads it on first
# use after fitting its threads to an address-space limit (app/lazy_blas.cpp,
# app/address_limit.h).
add_library(stun_blas INTERFACE)
target_link_libraries(stun_blas
                      INTERFACE "$<$<NOT:$<BOOL:$<TARGET_PROPERTY:STUN_LAZY_BLAS>>>:BLAS::BLAS>")
include(StunOpenCV)
find_package(HDF5 REQUIRED COMPONENTS C)
find_package(nanoflann REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nlohmann_json REQUIRED)
find_package(CLI11 2.1 REQUIRED CONFIG)  # the command line (app/cli.h)
find_package(PkgConfig REQUIRED)
pkg_check_modules(MATIO REQUIRED IMPORTED_TARGET matio)
find_package(Qt6 REQUIRED COMPONENTS Core Gui Widgets Test)
qt_standard_project_setup()

add_compile_definitions(STUN_VERSION="${PROJECT_VERSION}")
# The release's date: the man page's and the Debian changelog's (keep it
# with the AppStream metainfo's <release>, resources/).
set(STUN_RELEASE_DATE 2026-12-16)
execute_process(COMMAND date -u -R -d ${STUN_RELEASE_DATE} OUTPUT_VARIABLE STUN_RELEASE_DATE_RFC2822
                OUTPUT_STRIP_TRAILING_WHITESPACE)

# Installed as Debian lays a package out: the user guide, copyright and
# changelog under share/doc/stun-studio (the package's name, whatever
# CMAKE_INSTALL_DOCDIR says).
set(CMAKE_INSTALL_DEFAULT_DIRECTORY_PERMISSIONS OWNER_READ OWNER_WRITE OWNER_EXECUTE GROUP_READ
    GROUP_EXECUTE WORLD_READ WORLD_EXECUTE)
include(GNUInstallDirs)
set(STUN_INSTALL_DOCDIR ${CMAKE_INSTALL_DATAROOTDIR}/doc/stun-studio)

enable_testing()

add_subdirectory(core)
add_subdirectory(ui)
add_subdirectory(app)
add_subdirectory(resources)
include(StunPackage)  # the user guide, the man page, the install and the .deb
if(STUN_BUILD_TESTS)
  add_subdirectory(tests)
  add_subdirectory(bench)
endif()

# `cmake --build build --target format-check` fails on unformatted sources;
# `--target format` rewrites them (.clang-format, Google based).
find_program(CLANG_FORMAT clang-format)
if(CLANG_FORMAT)
  file(GLOB_RECURSE STUN_FORMAT_SOURCES CONFIGURE_DEPENDS
       ${PROJECT_SOURCE_DIR}/core/*.h ${PROJECT_SOURCE_DIR}/core/*.cpp
       ${PROJECT_SOURCE_DIR}/ui/*.h ${PROJECT_SOURCE_DIR}/ui/*.cpp
       ${PROJECT_SOURCE_DIR}/app/*.h ${PROJECT_SOURCE_DIR}/app/*.cpp
       ${PROJECT_SOURCE_DIR}/tests/*.h ${PROJECT_SOURCE_DIR}/tests/*.cpp
       ${PROJECT_SOURCE_DIR}/bench/*.h ${PROJECT_SOURCE_DIR}/bench/*.cpp)
  add_custom_target(format-check COMMAND ${CLANG_FORMAT} --dry-run --Werror ${STUN_FORMAT_SOURCES}
                    COMMENT "Checking formatting" VERBATIM)
  add_custom_target(format COMMAND ${CLANG_FORMAT} -i ${STUN_FORMAT_SOURCES} VERBATIM)
  # The same check as a test, so the suite (and CI, README command 2) fails
  # on an unformatted source.
  if(STUN_BUILD_TESTS)
    add_test(NAME style/format COMMAND ${CLANG_FORMAT} --dry-run --Werror ${STUN_FORMAT_SOURCES})
  endif()
elseif(STUN_BUILD_TESTS)
  message(WARNING "clang-format not found: no style/format test (scripts/setup.sh --test installs it)")
endif()

# Layers only point down: scripts/check_layers.py (which holds the layer
# order) fails on an include or a CMake link that reaches up; its self-test
# shows it catches both on a small tree.
if(STUN_BUILD_TESTS)
  add_test(NAME style/layers COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/scripts/check_layers.py
                                     --root ${PROJECT_SOURCE_DIR})
  add_test(NAME style/layers_self_test
           COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/scripts/check_layers.py --self-test)
endif()

# clang-tidy (.clang-tidy, every warning an error) through scripts/tidy.py,
# which reads a compile database configured without GCC's precompiled
# headers: the test style/tidy checks every source that does not include
# LibTorch (minutes); `cmake --build build --target tidy` checks them all
# (LibTorch's headers make that over half an hour on two cores), the
# pre-merge check for a change to a LibTorch-including file.
find_program(CLANG_TIDY clang-tidy)
if(CLANG_TIDY)
  add_custom_target(tidy COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/scripts/tidy.py
                                 --build-dir ${PROJECT_BINARY_DIR} --all
                    COMMENT "clang-tidy over core, ui and app" VERBATIM USES_TERMINAL)
  if(STUN_BUILD_TESTS)
    add_test(NAME style/tidy COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/scripts/tidy.py
                                     --build-dir ${PROJECT_BINARY_DIR})
    # Both cores, alone: it runs clang-tidy two files at a time.
    set_tests_properties(style/tidy PROPERTIES RUN_SERIAL TRUE PROCESSORS 2 TIMEOUT 1200)
  endif()
elseif(STUN_BUILD_TESTS)
  message(WARNING "clang-tidy not found: no style/tidy test (scripts/setup.sh --test installs it)")
endif()
