# Benchmark programs (not tests): one executable per bench_*.cpp, into bin/.
# Run them with scripts/bench.sh (README.md, "Benchmarks").
find_package(benchmark QUIET)
file(GLOB TRAILSIM_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
foreach(src ${TRAILSIM_BENCH_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE trailsim_cli)
  target_compile_definitions(${name} PRIVATE TRAILSIM_SHARED_SCENES="${CMAKE_SOURCE_DIR}/../shared/scenes")
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
endforeach()
