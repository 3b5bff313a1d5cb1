# libFuzzer targets (clang only): the trace reader, the scene loaders and the
# unit model's configuration parser. Built when TRAILSIM_FUZZ is on; each runs
# as a ctest test labelled "fuzz" for TRAILSIM_FUZZ_SECONDS on a copy of its
# seed corpus (tests/fuzz/corpus/NAME). scripts/fuzz.sh runs them longer.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "TRAILSIM_FUZZ needs clang (CXX=clang++): libFuzzer is part of clang")
endif()
set(TRAILSIM_FUZZ_SECONDS 20 CACHE STRING "seconds each fuzz target runs under ctest")
file(GLOB TRAILSIM_FUZZ_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_*.cpp)
foreach(src ${TRAILSIM_FUZZ_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  string(REPLACE "fuzz_" "" target_name ${name})
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE trailsim_all)
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
  add_test(NAME ${name}
    COMMAND ${CMAKE_COMMAND} -E env ASAN_OPTIONS=detect_leaks=1
      ${CMAKE_SOURCE_DIR}/scripts/run_fuzzer.sh $<TARGET_FILE:${name}>
      ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${target_name} ${TRAILSIM_FUZZ_SECONDS})
  set_tests_properties(${name} PROPERTIES LABELS fuzz TIMEOUT 600)
endforeach()
