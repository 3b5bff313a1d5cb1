cmake_minimum_required(VERSION 3.25)
project(trailsim VERSION 0.1.0 LANGUAGES CXX)

# trailsim: a simulator of a BVH traversal unit (see README.md).
# Options are prefixed TRAILSIM_ (STYLE.md item 13).
option(TRAILSIM_CUDA "Build the CUDA kernels when nvcc is found" ON)
option(TRAILSIM_TESTS "Build the tests (only when trailsim is the top-level project)" ON)
option(TRAILSIM_BENCH "Build the benchmark programs" ON)
option(TRAILSIM_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(TRAILSIM_FUZZ "Build the libFuzzer targets in tests/fuzz (needs clang)" OFF)
set(TRAILSIM_CUDA_ARCHITECTURES "75;86;90" CACHE STRING
    "CUDA architectures to build (sm_52 for a Titan X needs CUDA 12 or older)")

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# The traversal core must give the same float results on host and device:
# no FMA contraction on either side (see sim/core/platform.h).
add_compile_options($<$<COMPILE_LANGUAGE:CXX>:-ffp-contract=off>)
add_compile_options($<$<COMPILE_LANGUAGE:CXX>:-Wall> $<$<COMPILE_LANGUAGE:CXX>:-Wextra>)

if(TRAILSIM_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

if(TRAILSIM_FUZZ)
  # Coverage for libFuzzer in every library the targets reach.
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()

find_package(embree 3 REQUIRED)
find_package(TinyGLTF REQUIRED)
find_package(tinyobjloader REQUIRED)
find_package(OpenEXR 3 REQUIRED)
find_package(glm REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(fmt REQUIRED)
find_package(zstd REQUIRED)
find_package(Threads REQUIRED)

# The RTL units (rtl_model/rtl) co-simulate through Verilator when it is
# installed (backtrack.impl = rtl, the RTL tests); without it they are left
# out and their tests skip, the rest builds as before. Yosys is only for
# scripts/synth.sh.
option(TRAILSIM_RTL "Build the Verilated RTL units when Verilator is found" ON)
set(TRAILSIM_HAVE_RTL OFF)
if(TRAILSIM_RTL)
  find_package(verilator 5 QUIET HINTS $ENV{VERILATOR_ROOT} /usr/share/verilator)
  if(verilator_FOUND)
    set(TRAILSIM_HAVE_RTL ON)
    message(STATUS "trailsim: Verilator ${verilator_VERSION} found, the RTL units are built")
  else()
    message(STATUS "trailsim: Verilator not found, the RTL units are not built (backtrack.impl=rtl is refused, "
                   "the RTL tests skip); scripts/deps.sh installs it")
  endif()
else()
  message(STATUS "trailsim: TRAILSIM_RTL=OFF, the RTL units are not built (backtrack.impl=rtl is refused, "
                 "the RTL tests skip)")
endif()

set(TRAILSIM_HAVE_CUDA OFF)
if(TRAILSIM_CUDA)
  include(CheckLanguage)
  check_language(CUDA)
  if(CMAKE_CUDA_COMPILER)
    set(CMAKE_CUDA_ARCHITECTURES "${TRAILSIM_CUDA_ARCHITECTURES}")
    enable_language(CUDA)
    set(TRAILSIM_HAVE_CUDA ON)
  else()
    message(STATUS "trailsim: nvcc not found, CUDA kernels are not built")
  endif()
endif()

add_subdirectory(sim)
add_subdirectory(traces)
add_subdirectory(rtl_model)
if(TRAILSIM_HAVE_CUDA)
  add_subdirectory(cuda)
endif()
# The program sits above every library (include arrows point down):
# cli -> rtl_model, cuda -> traces -> sim.
add_subdirectory(cli)

if(TRAILSIM_BENCH)
  add_subdirectory(tests/bench)
endif()

if(TRAILSIM_FUZZ)
  enable_testing()
  add_subdirectory(tests/fuzz)
endif()

if(TRAILSIM_TESTS AND PROJECT_IS_TOP_LEVEL)
  enable_testing()
  add_subdirectory(tests)
endif()
