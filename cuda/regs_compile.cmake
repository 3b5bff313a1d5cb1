# Runs one device-only compile of kernels.cu with ptxas -v and keeps its
# report. cmake -DNVCC=... -DARGS=<nvcc options file> -DLOG=<report> -DARCH=sm_NN -P regs_compile.cmake
foreach(v NVCC ARGS LOG ARCH)
  if(NOT DEFINED ${v})
    message(FATAL_ERROR "regs_compile.cmake: -D${v}=... is required")
  endif()
endforeach()
execute_process(COMMAND "${NVCC}" --options-file "${ARGS}"
  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  file(REMOVE "${LOG}")
  message(FATAL_ERROR "nvcc failed (${rc}) compiling the trailsim kernels for ${ARCH}:\n${out}${err}")
endif()
file(WRITE "${LOG}" "${out}${err}")
