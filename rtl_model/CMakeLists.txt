# trailsim_rtl: the cycle-level model of the traversal unit and the
# functional and sampled models beside it.
file(GLOB_RECURSE TRAILSIM_RTL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
if(TRAILSIM_RTL_SOURCES)
  add_library(trailsim_rtl STATIC ${TRAILSIM_RTL_SOURCES})
  target_include_directories(trailsim_rtl PUBLIC ${CMAKE_SOURCE_DIR})
  target_link_libraries(trailsim_rtl PUBLIC trailsim_traces trailsim_core)
else()
  add_library(trailsim_rtl INTERFACE)
  target_link_libraries(trailsim_rtl INTERFACE trailsim_traces trailsim_core)
endif()
