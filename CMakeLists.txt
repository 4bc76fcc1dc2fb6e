cmake_minimum_required(VERSION 3.25)
project(auface VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

option(AUFACE_WERROR "Treat compiler warnings as errors (CI turns this on)" OFF)
option(AUFACE_BUILD_TESTS "Build the GoogleTest suite" ON)
option(AUFACE_BUILD_BENCH "Build the auface-bench harness" ON)
option(AUFACE_SANITIZE "Build with AddressSanitizer + UBSan (any compiler; AUFACE_FUZZ implies it)" OFF)
option(AUFACE_FUZZ "Build the libFuzzer targets of every parser, everything under ASan + UBSan (clang; tools/fuzz.sh, tools/test.sh --sanitize)" OFF)

if(AUFACE_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "auface: AUFACE_FUZZ needs clang (libFuzzer): configure with -DCMAKE_CXX_COMPILER=clang++ (tools/fuzz.sh does)")
  endif()
  # Everything instrumented for coverage (the fuzz targets add the fuzzer's main; the test
  # suite keeps its own) and checked by the sanitizers.
  add_compile_options(-fsanitize=fuzzer-no-link)
  set(AUFACE_SANITIZE ON)
endif()
if(AUFACE_SANITIZE)
  # The whole project (engine, CLI, tests) under ASan + UBSan; any report ends the process.
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(AufaceDependencies)
include(AufaceShaders)

add_library(auface_warnings INTERFACE)
target_compile_options(auface_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor
  # Vulkan structs are initialised as {VK_STRUCTURE_TYPE_...}: the rest is zero by design.
  -Wno-missing-field-initializers)
if(AUFACE_WERROR)
  target_compile_options(auface_warnings INTERFACE -Werror)
endif()

add_subdirectory(engine)
add_subdirectory(trainer)
add_subdirectory(app)
if(AUFACE_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(AUFACE_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(AUFACE_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
