cmake_minimum_required(VERSION 3.25)

file(READ "${CMAKE_CURRENT_SOURCE_DIR}/VERSION" KILN_VERSION)
string(STRIP "${KILN_VERSION}" KILN_VERSION)
project(kiln VERSION ${KILN_VERSION} LANGUAGES C CXX)

option(KILN_BUILD_TESTS "Build the GoogleTest suite" ON)
option(KILN_SANITIZE "Build host code with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(KILN_WERROR "Treat warnings as errors" OFF)
option(KILN_ENABLE_CUDA "Build the CUDA backend when nvcc is found" ON)
option(KILN_FUZZ "Build the libFuzzer targets of tests/fuzz (clang; implies ASan + UBSan)" OFF)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
    set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

# CUDA is optional: auto-detected at /usr/local/cuda, the build works without it.
set(KILN_HAVE_CUDA OFF)
if(KILN_ENABLE_CUDA)
    if(NOT CMAKE_CUDA_COMPILER AND EXISTS /usr/local/cuda/bin/nvcc)
        set(CMAKE_CUDA_COMPILER /usr/local/cuda/bin/nvcc)
    endif()
    include(CheckLanguage)
    check_language(CUDA)
    if(CMAKE_CUDA_COMPILER)
        if(NOT DEFINED CMAKE_CUDA_ARCHITECTURES)
            set(CMAKE_CUDA_ARCHITECTURES 90) # H100; "native" fails on machines without a GPU
        endif()
        enable_language(CUDA)
        # CMake 3.25 does not know nvcc's C++20 flag (and CUDA_STANDARD falls back to CXX_STANDARD):
        # teach it the flag instead of passing -std=c++20 twice.
        set(CMAKE_CUDA20_STANDARD_COMPILE_OPTION "-std=c++20")
        set(CMAKE_CUDA20_EXTENSION_COMPILE_OPTION "-std=c++20")
        set(CMAKE_CUDA_STANDARD 20)
        set(CMAKE_CUDA_STANDARD_REQUIRED ON)
        set(CMAKE_CUDA_FLAGS "${CMAKE_CUDA_FLAGS} --expt-relaxed-constexpr -lineinfo")
        set(KILN_HAVE_CUDA ON)
    endif()
endif()
message(STATUS "Kiln ${KILN_VERSION}: CUDA backend ${KILN_HAVE_CUDA}")

set(KILN_WARNINGS -Wall -Wextra -Wpedantic -Wshadow -Wdouble-promotion)
if(KILN_WERROR)
    list(APPEND KILN_WARNINGS -Werror)
endif()

if(KILN_SANITIZE)
    add_compile_options($<$<COMPILE_LANGUAGE:CXX>:-fsanitize=address,undefined>
                        $<$<COMPILE_LANGUAGE:CXX>:-fno-omit-frame-pointer>)
    add_link_options(-fsanitize=address,undefined)
endif()

# libFuzzer build (docs/fuzzing.md): every object instrumented for coverage and sanitizers; the
# fuzz executables add -fsanitize=fuzzer at link time (tests/fuzz/CMakeLists.txt).
if(KILN_FUZZ)
    if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
        message(FATAL_ERROR "KILN_FUZZ needs clang (CC=clang CXX=clang++)")
    endif()
    add_compile_options($<$<COMPILE_LANGUAGE:CXX>:-fsanitize=fuzzer-no-link,address,undefined>
                        $<$<COMPILE_LANGUAGE:CXX>:-fno-sanitize-recover=all>
                        $<$<COMPILE_LANGUAGE:CXX>:-fno-omit-frame-pointer>)
    add_link_options(-fsanitize=address,undefined)
endif()

find_package(Threads REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)

# Static zstd for the lean runtime, when the archive exists (Debian's libzstd-dev ships it).
find_library(ZSTD_STATIC_LIB NAMES libzstd.a)
add_library(kiln_zstd INTERFACE)
if(ZSTD_STATIC_LIB)
    target_link_libraries(kiln_zstd INTERFACE ${ZSTD_STATIC_LIB})
    target_include_directories(kiln_zstd INTERFACE ${ZSTD_INCLUDE_DIRS})
else()
    target_link_libraries(kiln_zstd INTERFACE PkgConfig::ZSTD)
endif()

# Compile options every Kiln target shares.
add_library(kiln_options INTERFACE)
target_include_directories(kiln_options INTERFACE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_options(kiln_options INTERFACE $<$<COMPILE_LANGUAGE:CXX>:${KILN_WARNINGS}>)
target_compile_definitions(kiln_options INTERFACE KILN_VERSION="${KILN_VERSION}")

set(KILN_SHARED_ASSETS_DIR "${CMAKE_CURRENT_SOURCE_DIR}/../shared/assets" CACHE PATH
    "The shared assets folder (seed scenes, glTF models, meshes); tests skip when absent")

add_subdirectory(format)
add_subdirectory(runtime)
add_subdirectory(compiler)
add_subdirectory(tools)
add_subdirectory(bench/bvh_build)
add_subdirectory(bench/bvh) # optional Embree peer benchmark, not in the default build
add_subdirectory(bench/nee_efficiency)
add_subdirectory(bench/trace)
add_subdirectory(bench/exr_error)

if(KILN_BUILD_TESTS)
    enable_testing()
    add_subdirectory(tests)
endif()
