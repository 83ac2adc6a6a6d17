# Fuzz harnesses (tests/fuzz/, issue 15): one per parser. docs/fuzzing.md has the commands.
#
# Always: kg_fuzz_replay_<parser>, the harness linked with tests/fuzz/replay_main.cpp (the
# normal compiler, no libFuzzer), and a CTest entry fuzz_replay_<parser> that runs every file of
# tests/fuzz/corpus/<parser>/ through it: the seeds and every input that ever failed.
#
# With -DKINEGRAD_FUZZ=ON under clang: kg_fuzz_<parser>, the libFuzzer binary
# (-fsanitize=fuzzer,address,undefined); scripts/fuzz.sh runs them.
option(KINEGRAD_FUZZ "Build the libFuzzer harnesses (clang only)" OFF)

set(KINEGRAD_FUZZ_DIR ${CMAKE_CURRENT_SOURCE_DIR}/fuzz)
set(KINEGRAD_FUZZ_PARSERS virtual_links weights detector)
if(KINEGRAD_HAVE_URDF)
  list(APPEND KINEGRAD_FUZZ_PARSERS urdf)
endif()
if(KINEGRAD_HAVE_IO)
  list(APPEND KINEGRAD_FUZZ_PARSERS dataset_index image)
endif()


foreach(parser ${KINEGRAD_FUZZ_PARSERS})
  add_executable(kg_fuzz_replay_${parser} ${KINEGRAD_FUZZ_DIR}/fuzz_${parser}.cpp ${KINEGRAD_FUZZ_DIR}/replay_main.cpp)
  kinegrad_link_available(kg_fuzz_replay_${parser})
  add_test(NAME fuzz_replay_${parser} COMMAND kg_fuzz_replay_${parser} ${KINEGRAD_FUZZ_DIR}/corpus/${parser})
  # Built with the suite: CI's sanitizer stage builds only kinegrad_tests, and replaying the
  # corpus under ASan + UBSan is the point of keeping it.
  add_dependencies(kinegrad_tests kg_fuzz_replay_${parser})
  if(KINEGRAD_FUZZ)
    if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
      message(FATAL_ERROR "KINEGRAD_FUZZ=ON needs clang (libFuzzer); configure with CXX=clang++")
    endif()
    add_executable(kg_fuzz_${parser} ${KINEGRAD_FUZZ_DIR}/fuzz_${parser}.cpp)
    kinegrad_link_available(kg_fuzz_${parser})
    target_compile_options(kg_fuzz_${parser} PRIVATE -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined
                           -fno-omit-frame-pointer -g)
    target_link_options(kg_fuzz_${parser} PRIVATE -fsanitize=fuzzer,address,undefined)
  endif()
endforeach()
