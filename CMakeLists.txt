cmake_minimum_required(VERSION 3.25)
project(drape VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(DRAPE_NATIVE "Optimise for this machine's CPU (-march=native); off gives a portable x86-64 build" OFF)
option(DRAPE_WERROR "Treat compiler warnings as errors" OFF)
option(DRAPE_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(DRAPE_BUILD_TESTS "Build the unit tests" ON)
option(DRAPE_BUILD_BENCHMARKS "Build the Google Benchmark binaries" ON)

include(cmake/DrapeOptions.cmake)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Threads REQUIRED)
find_package(CLI11 2.1 REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(websocketpp REQUIRED)

# Standalone Asio has no CMake package: a header-only target with its required definition.
find_path(ASIO_INCLUDE_DIR asio.hpp REQUIRED)
add_library(drape_asio INTERFACE)
add_library(drape::asio ALIAS drape_asio)
target_include_directories(drape_asio SYSTEM INTERFACE ${ASIO_INCLUDE_DIR})
target_compile_definitions(drape_asio INTERFACE ASIO_STANDALONE)
target_link_libraries(drape_asio INTERFACE Threads::Threads)

# Where `drape serve` finds the viewer's files and the scenes unless told otherwise.
set(DRAPE_WEB_DIR "${PROJECT_SOURCE_DIR}/web" CACHE PATH "Default directory of the viewer's files")
set(DRAPE_SCENE_DIR "${PROJECT_SOURCE_DIR}/protocol/scenes" CACHE PATH "Default directory of scene files")

add_subdirectory(server/core)
add_subdirectory(server/net)
add_subdirectory(server/app)

if(DRAPE_BUILD_TESTS OR DRAPE_BUILD_BENCHMARKS)
  add_subdirectory(tests/support)
endif()
if(DRAPE_BUILD_TESTS)
  find_package(GTest REQUIRED)
  enable_testing()
  add_subdirectory(tests/unit)
  add_subdirectory(tests/protocol)
endif()
if(DRAPE_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  add_subdirectory(tests/bench)
endif()
