# One GoogleTest executable per tests/test_*.cpp; ctest sees every test case.
# Labels: tests whose file name ends in _long are labelled "long" and are left
# out of the default run (ctest -LE long); see README.md.
find_package(GTest REQUIRED)
include(GoogleTest)
file(GLOB TRAILSIM_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(src ${TRAILSIM_TEST_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE trailsim_cli GTest::gmock GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    TRAILSIM_SHARED_SCENES="${CMAKE_SOURCE_DIR}/../shared/scenes"
    TRAILSIM_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
    TRAILSIM_BINARY="$<TARGET_FILE:trailsim>")
  set(labels unit)
  if(name MATCHES "_long$")
    set(labels long)
  endif()
  if(name MATCHES "_gpu$")
    set(labels gpu)  # skips itself in milliseconds where there is no GPU
  endif()
  gtest_discover_tests(${name} PROPERTIES LABELS "${labels}" DISCOVERY_TIMEOUT 60)
endforeach()

# The benchmark programs are not tests, but how they refuse bad arguments is
# checked (they exit before any scene is built): the message, and a non-zero exit.
if(TARGET bench_rtl)
  add_test(NAME BenchRtl.RefusesAnUnknownMethod COMMAND bench_rtl --only foo)
  set_tests_properties(BenchRtl.RefusesAnUnknownMethod PROPERTIES LABELS unit
                       PASS_REGULAR_EXPRESSION "bench_rtl: error: --only foo: no such method")
  add_test(NAME BenchRtl.RefusesANonNumber COMMAND bench_rtl --rays-width abc)
  set_tests_properties(BenchRtl.RefusesANonNumber PROPERTIES LABELS unit
                       PASS_REGULAR_EXPRESSION "bench_rtl: error: --rays-width wants a whole number from 1 to 16384, got 'abc'")
  add_test(NAME BenchRtl.BadArgumentsExitNonZero COMMAND bench_rtl --repeat 0)
  set_tests_properties(BenchRtl.BadArgumentsExitNonZero PROPERTIES LABELS unit WILL_FAIL TRUE)
endif()

# Layering (README.md, "Layout"): every include arrow points down the floors
# tests -> cli -> rtl_model, cuda -> traces -> sim. The second test runs the
# checker on a fixture tree with one upward include, which it must refuse.
find_package(Python3 COMPONENTS Interpreter)
if(Python3_Interpreter_FOUND)
  add_test(NAME Layout.IncludesPointDown
           COMMAND ${Python3_EXECUTABLE} ${CMAKE_SOURCE_DIR}/scripts/include_graph.py --check)
  add_test(NAME Layout.CheckerRefusesAnUpwardInclude
           COMMAND ${Python3_EXECUTABLE} ${CMAKE_SOURCE_DIR}/scripts/include_graph.py --check
                   --root ${CMAKE_CURRENT_SOURCE_DIR}/data/layering_fault)
  set_tests_properties(Layout.IncludesPointDown PROPERTIES LABELS unit)
  set_tests_properties(Layout.CheckerRefusesAnUpwardInclude PROPERTIES LABELS unit
    PASS_REGULAR_EXPRESSION "sim/core/upward.h:3: #include \"cli/common.h\": sim -> cli points up.*include_graph: 1 include\\(s\\) point up")
endif()

# The GPU check script (cuda/gpu_check.sh) is run on a GPU machine only, but
# its plan and its refusal are checked everywhere: --plan must print valid
# JSON with every timing scene and trace-file run, and where no NVIDIA driver
# is installed it must refuse at once (exit 2, before any build).
if(Python3_Interpreter_FOUND)
  add_test(NAME GpuCheck.PlanListsEveryRun
           COMMAND bash -c "'${CMAKE_SOURCE_DIR}/cuda/gpu_check.sh' --plan | '${Python3_EXECUTABLE}' -c 'import json,sys; d=json.load(sys.stdin); assert [t[\"scene\"] for t in d[\"timing\"]]==[\"armadillo\",\"conference\",\"dragon\",\"buddha\"], d; assert len(d[\"trace_files\"])==24, len(d[\"trace_files\"]); print(\"plan ok\")'")
  set_tests_properties(GpuCheck.PlanListsEveryRun PROPERTIES LABELS unit PASS_REGULAR_EXPRESSION "plan ok")
endif()
find_program(TRAILSIM_NVIDIA_SMI nvidia-smi)
if(NOT TRAILSIM_NVIDIA_SMI)
  add_test(NAME GpuCheck.RefusesWithoutAGpu
           COMMAND bash -c "OUT='${CMAKE_CURRENT_BINARY_DIR}/gpu_check_refusal' bash '${CMAKE_SOURCE_DIR}/cuda/gpu_check.sh'; echo exit=$?")
  set_tests_properties(GpuCheck.RefusesWithoutAGpu PROPERTIES LABELS unit
                       PASS_REGULAR_EXPRESSION "no NVIDIA GPU here: nvidia-smi is not installed.*exit=2")
endif()

# Presets are compiled into the program: a copy of the binary outside any
# build or source tree still lists them and replays with one.
add_test(NAME Presets.WorkFromACopiedBinary
         COMMAND bash -c "d=$(mktemp -d) && cp '$<TARGET_FILE:trailsim>' \"$d/trailsim\" && cd / && \"$d/trailsim\" config --presets | grep -c '^gpu-titanx$\\|^unit$'; rc=$?; rm -rf \"$d\"; exit $rc")
set_tests_properties(Presets.WorkFromACopiedBinary PROPERTIES LABELS unit PASS_REGULAR_EXPRESSION "^2\n")
