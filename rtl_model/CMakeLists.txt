# trailsim_rtl: the cycle-level model of the traversal unit and the
# functional and sampled models beside it.
file(GLOB_RECURSE TRAILSIM_RTL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
# The wrappers of the Verilated RTL units (backtrack.impl = rtl) only where
# Verilator is (see the top CMakeLists.txt).
if(NOT TRAILSIM_HAVE_RTL)
  list(FILTER TRAILSIM_RTL_SOURCES EXCLUDE REGEX "/rtl_[a-z_]+\\.cpp$")
endif()
if(TRAILSIM_RTL_SOURCES)
  add_library(trailsim_rtl STATIC ${TRAILSIM_RTL_SOURCES})
  target_include_directories(trailsim_rtl PUBLIC ${CMAKE_SOURCE_DIR})
  target_link_libraries(trailsim_rtl PUBLIC trailsim_traces trailsim_core)
else()
  add_library(trailsim_rtl INTERFACE)
  target_link_libraries(trailsim_rtl INTERFACE trailsim_traces trailsim_core)
endif()

if(TRAILSIM_HAVE_RTL)
  # The SystemVerilog units (rtl_model/rtl) as C++ classes, built with the
  # parameters the wrappers declare (RtlBacktrack::kSlots, kLanes, kLatency,
  # kMaxOnchip; RtlHashLookup::kSlots, kLanes, kLatency): 64-bit trail and
  # key registers hold every tree a 64-bit key can. Verilator's lint is on
  # (-Wall): a warning stops the build. The hash unit takes one reply per
  # table a cycle (rtl_hash_lookup.h says why that is exact), the backtrack
  # unit LANES walk replies.
  set(RTL ${CMAKE_CURRENT_SOURCE_DIR}/rtl)
  add_library(trailsim_vrtl STATIC)
  verilate(trailsim_vrtl PREFIX Vbt_unit TOP_MODULE bt_unit
           SOURCES ${RTL}/ts_fifo.sv ${RTL}/bt_core.sv ${RTL}/bt_regs_next.sv ${RTL}/bt_unit.sv
           VERILATOR_ARGS -Wall -O3 --x-assign fast --x-initial fast
                          -GTW=64 -GKW=64 -GRW=32 -GSLOTS=256 -GLAT=1 -GMAXN=64 -GLANES=16)
  verilate(trailsim_vrtl PREFIX Vhash_unit TOP_MODULE hash_unit
           SOURCES ${RTL}/ts_fifo.sv ${RTL}/mod_add.sv ${RTL}/hash_pipe.sv ${RTL}/hash_slot_calc.sv ${RTL}/hash_unit.sv
           VERILATOR_ARGS -Wall -O3 --x-assign fast --x-initial fast
                          -GKW=64 -GSLOTS=256 -GLAT=4)
  # Generated code: the project's warnings are for its own sources.
  target_compile_options(trailsim_vrtl PRIVATE -w)
  set_target_properties(trailsim_vrtl PROPERTIES POSITION_INDEPENDENT_CODE ON)
  target_link_libraries(trailsim_rtl PUBLIC trailsim_vrtl)
  # Verilator's headers as system headers: the project's warnings are for
  # its own code.
  target_include_directories(trailsim_rtl SYSTEM PUBLIC ${VERILATOR_ROOT}/include ${VERILATOR_ROOT}/include/vltstd)
  target_compile_definitions(trailsim_rtl PUBLIC TRAILSIM_HAVE_RTL=1)
else()
  target_compile_definitions(trailsim_rtl PUBLIC TRAILSIM_HAVE_RTL=0)
endif()
