# cmake -DOBJECTS=<obj;...> -DNM=<nm> -DOBJDUMP=<objdump> -DSTAMP=<file> -P CheckVariantObject.cmake
#
# A variant's object (the same source compiled for AVX2 or AVX-512 next to the baseline build:
# src/control/jet_code_variant.cc, src/aero/aero_kernels_variant.cc) may be linked next to the
# baseline code only if the linker cannot merge any of its functions with the baseline's
# (control/jet_code.h, "Why this is safe to link"; aero/aero_code.h):
# - it defines no weak ('W', 'V', 'w', 'v') or unique ('u') symbol: each would be an inline
#   function or variable the baseline also defines, and the linker keeps one of the two copies.
#   DW.ref.__gxx_personality_v0 (the exception personality's address, data the same in every
#   object) is the one exception;
# - its static initializer (run at load time on every CPU) uses no vector register, so loading
#   the program never executes an AVX instruction;
# - it contains no fused multiply-add (vfmadd..., vfmsub..., vfnmadd..., vfnmsub...): one
#   rounding instead of two would make its results differ from the baseline's in the last bits.
# Writes STAMP when both hold; fails the build with the offending symbols or lines otherwise.

foreach(var OBJECTS NM OBJDUMP STAMP)
  if(NOT DEFINED ${var} OR "${${var}}" STREQUAL "")
    message(FATAL_ERROR "CheckVariantObject.cmake: ${var} is not set")
  endif()
endforeach()

foreach(object IN LISTS OBJECTS)
  execute_process(COMMAND "${NM}" --defined-only "${object}" OUTPUT_VARIABLE symbols
                  RESULT_VARIABLE nm_result ERROR_VARIABLE nm_error)
  if(NOT nm_result EQUAL 0)
    message(FATAL_ERROR "CheckVariantObject: ${NM} failed on ${object}: ${nm_error}")
  endif()
  string(REPLACE "\n" ";" lines "${symbols}")
  set(mergeable "")
  foreach(line IN LISTS lines)
    if(line MATCHES "^[0-9a-fA-F]* *([A-Za-z]) (.*)$")
      set(type "${CMAKE_MATCH_1}")
      set(name "${CMAKE_MATCH_2}")
      if(type MATCHES "^[WVwvu]$" AND NOT name STREQUAL "DW.ref.__gxx_personality_v0")
        list(APPEND mergeable "${type} ${name}")
      endif()
    endif()
  endforeach()
  if(mergeable)
    list(JOIN mergeable "\n  " text)
    message(FATAL_ERROR "CheckVariantObject: ${object} defines symbols the linker could merge with "
                        "the baseline build's (an inline function not inlined into the flattened "
                        "entry; control/jet_code.h):\n  ${text}")
  endif()

  execute_process(COMMAND "${OBJDUMP}" -d --no-show-raw-insn "${object}" OUTPUT_VARIABLE code
                  RESULT_VARIABLE objdump_result ERROR_VARIABLE objdump_error)
  if(NOT objdump_result EQUAL 0)
    message(FATAL_ERROR "CheckVariantObject: ${OBJDUMP} failed on ${object}: ${objdump_error}")
  endif()
  string(REPLACE "\n" ";" lines "${code}")
  set(in_initializer FALSE)
  set(found_initializer FALSE)
  foreach(line IN LISTS lines)
    if(line MATCHES "^[0-9a-fA-F]+ <(.*)>:$")
      if(CMAKE_MATCH_1 MATCHES "^_GLOBAL__sub_I")
        set(in_initializer TRUE)
        set(found_initializer TRUE)
      else()
        set(in_initializer FALSE)
      endif()
    elseif(in_initializer AND line MATCHES "%[xyz]mm")
      message(FATAL_ERROR "CheckVariantObject: the static initializer of ${object} uses a vector "
                          "register, which would run on every CPU at load time:\n  ${line}")
    endif()
    if(line MATCHES "[ \t]vf(n?)m(add|sub)")
      message(FATAL_ERROR "CheckVariantObject: ${object} contains a fused multiply-add, which "
                          "rounds differently from the baseline:\n  ${line}")
    endif()
  endforeach()
endforeach()

file(WRITE "${STAMP}" "checked: ${OBJECTS}\n")
