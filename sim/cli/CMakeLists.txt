# The trailsim program: one binary, one subcommand per cmd_*.cpp.
file(GLOB TRAILSIM_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cmd_*.cpp)
add_library(trailsim_all INTERFACE)
target_link_libraries(trailsim_all INTERFACE trailsim_rtl trailsim_traces trailsim_core OpenEXR::OpenEXR CLI11::CLI11)
add_library(trailsim_cli STATIC ${TRAILSIM_CLI_SOURCES} ${CMAKE_CURRENT_SOURCE_DIR}/common.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/heatmap.cpp)
target_link_libraries(trailsim_cli PUBLIC trailsim_all)
target_compile_definitions(trailsim_cli PUBLIC TRAILSIM_VERSION="${PROJECT_VERSION}"
  TRAILSIM_REGS_JSON="${CMAKE_BINARY_DIR}/cuda/regs.json")
if(TRAILSIM_HAVE_CUDA)
  target_link_libraries(trailsim_cli PUBLIC trailsim_cuda)
  target_compile_definitions(trailsim_cli PUBLIC TRAILSIM_HAVE_CUDA)
endif()
add_executable(trailsim ${CMAKE_CURRENT_SOURCE_DIR}/main.cpp)
target_link_libraries(trailsim PRIVATE trailsim_cli)
set_target_properties(trailsim PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
