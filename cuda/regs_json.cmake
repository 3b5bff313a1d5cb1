# Turns the ptxas -v reports of kernels.cu (one per architecture) into
# regs.json: per kernel and architecture, registers per thread, barriers,
# stack frame (local memory) bytes, spill store and load bytes, constant bank 0
# bytes (null where ptxas does not report them). Kernel names are extern "C" (trailsim_<record|time|compact>_<method>),
# so they need no demangling.
# cmake "-DLOGS=a.log,b.log" -DOUT=regs.json -DNVCC_VERSION=13.0.88 "-DFLAGS=..." -P regs_json.cmake
foreach(v LOGS OUT)
  if(NOT DEFINED ${v})
    message(FATAL_ERROR "regs_json.cmake: -D${v}=... is required")
  endif()
endforeach()
string(REPLACE "," ";" logs "${LOGS}")

set(method_order stack restart parent hash -)
set(kind_order recording timing compaction)

function(json_str out s)
  string(REPLACE "\\" "\\\\" s "${s}")
  string(REPLACE "\"" "\\\"" s "${s}")
  set(${out} "\"${s}\"" PARENT_SCOPE)
endfunction()

set(entries "")    # "<sort key>|<json object>"
set(functions "")  # non-entry functions (a callee ptxas did not inline)
set(archs "")
foreach(log IN LISTS logs)
  if(NOT EXISTS "${log}")
    message(FATAL_ERROR "regs_json.cmake: ${log} is missing")
  endif()
  file(STRINGS "${log}" lines)
  set(entry "")
  set(arch "")
  set(props_of "")
  foreach(line IN LISTS lines)
    if(line MATCHES "Compiling entry function '([^']+)' for '(sm_[0-9a-z]+)'")
      set(entry "${CMAKE_MATCH_1}")
      set(arch "${CMAKE_MATCH_2}")
      list(APPEND archs "${arch}")
      set(frame_${entry} 0)
      set(stores_${entry} 0)
      set(loads_${entry} 0)
    elseif(line MATCHES "Function properties for ([^ ]+)")
      set(props_of "${CMAKE_MATCH_1}")
    elseif(line MATCHES "([0-9]+) bytes stack frame, ([0-9]+) bytes spill stores, ([0-9]+) bytes spill loads")
      if(props_of STREQUAL entry)
        set(frame_${entry} ${CMAKE_MATCH_1})
        set(stores_${entry} ${CMAKE_MATCH_2})
        set(loads_${entry} ${CMAKE_MATCH_3})
      elseif(props_of)
        json_str(fname "${props_of}")
        list(APPEND functions
          "{\"name\": ${fname}, \"arch\": \"${arch}\", \"stack_frame_bytes\": ${CMAKE_MATCH_1}, \"spill_store_bytes\": ${CMAKE_MATCH_2}, \"spill_load_bytes\": ${CMAKE_MATCH_3}}")
      endif()
    elseif(line MATCHES "Used ([0-9]+) registers" AND entry)
      set(regs ${CMAKE_MATCH_1})
      set(barriers 0)
      set(cmem null)  # sm_90 and newer do not report constant bank 0
      set(cumulative ${frame_${entry}})
      if(line MATCHES "used ([0-9]+) barriers")
        set(barriers ${CMAKE_MATCH_1})
      endif()
      if(line MATCHES "([0-9]+) bytes cmem\\[0\\]")
        set(cmem ${CMAKE_MATCH_1})
      endif()
      if(line MATCHES "([0-9]+) bytes cumulative stack size")
        set(cumulative ${CMAKE_MATCH_1})
      endif()
      set(method "-")
      set(kind "other")
      if(entry MATCHES "^trailsim_record_(.+)$")
        set(kind recording)
        set(method "${CMAKE_MATCH_1}")
      elseif(entry MATCHES "^trailsim_time_(.+)$")
        set(kind timing)
        set(method "${CMAKE_MATCH_1}")
      elseif(entry MATCHES "^trailsim_compact_")
        set(kind compaction)
      endif()
      list(FIND kind_order "${kind}" ki)
      list(FIND method_order "${method}" mi)
      math(EXPR ki "${ki} + 1")
      math(EXPR mi "${mi} + 1")
      json_str(jname "${entry}")
      json_str(jmethod "${method}")
      list(APPEND entries
        "${arch}-${ki}${mi}-${entry}|{\"name\": ${jname}, \"method\": ${jmethod}, \"kind\": \"${kind}\", \"arch\": \"${arch}\", \"registers\": ${regs}, \"barriers\": ${barriers}, \"stack_frame_bytes\": ${frame_${entry}}, \"cumulative_stack_bytes\": ${cumulative}, \"spill_store_bytes\": ${stores_${entry}}, \"spill_load_bytes\": ${loads_${entry}}, \"cmem0_bytes\": ${cmem}}")
      set(entry "")
    endif()
  endforeach()
endforeach()
list(SORT entries)
list(REMOVE_DUPLICATES archs)

set(body "")
foreach(e IN LISTS entries)
  string(FIND "${e}" "|" bar)
  math(EXPR bar "${bar} + 1")
  string(SUBSTRING "${e}" ${bar} -1 obj)
  if(body)
    string(APPEND body ",\n")
  endif()
  string(APPEND body "    ${obj}")
endforeach()
set(fbody "")
foreach(f IN LISTS functions)
  if(fbody)
    string(APPEND fbody ",\n")
  endif()
  string(APPEND fbody "    ${f}")
endforeach()
set(arch_json "")
foreach(a IN LISTS archs)
  if(arch_json)
    string(APPEND arch_json ", ")
  endif()
  string(APPEND arch_json "\"${a}\"")
endforeach()
json_str(jflags "${FLAGS}")
json_str(jnvcc "${NVCC_VERSION}")
set(text "{
  \"format\": \"trailsim-regs\",
  \"version\": 1,
  \"source\": \"cuda/kernels.cu\",
  \"report\": \"ptxas -v\",
  \"nvcc_version\": ${jnvcc},
  \"device_flags\": ${jflags},
  \"threads_per_block\": 128,
  \"architectures\": [${arch_json}],
  \"kernels\": [
${body}
  ],
  \"functions\": [
${fbody}
  ]
}
")
# Written through a temporary file so that a reader never sees half a report.
file(WRITE "${OUT}.tmp" "${text}")
file(RENAME "${OUT}.tmp" "${OUT}")
