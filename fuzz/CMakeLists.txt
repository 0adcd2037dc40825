# The libFuzzer harnesses, one per file (fuzz/README.md). With SANRL_FUZZ (the `fuzz`
# preset, clang) each is a fuzzer, and CTest runs each for 10 s (label fuzz) over a working
# corpus in the build tree seeded from fuzz/corpus/<h> and fuzz/regressions/<h>; elsewhere
# each is a replay executable (replay_main.cpp) that the normal suite runs over those two
# directories.
set(sanrl_fuzz_harnesses network map world request rosbridge spread)
set(sanrl_fuzz_libs_network sanrl::agent)
set(sanrl_fuzz_libs_map sanrl::sim)
set(sanrl_fuzz_libs_world sanrl::sim)
set(sanrl_fuzz_libs_request sanrl::api)
set(sanrl_fuzz_libs_rosbridge sanrl::sim nlohmann_json::nlohmann_json)
set(sanrl_fuzz_libs_spread sanrl::sim)
# The codec alone: the rest of sanrl::robot_bridge is Beast's client and server, long to
# build under the sanitizers and not on the codec's path.
set(sanrl_fuzz_sources_rosbridge ${PROJECT_SOURCE_DIR}/robot_bridge/rosbridge.cpp)

set(sanrl_fuzz_time 10 CACHE STRING "seconds CTest runs each harness for (SANRL_FUZZ)")

foreach(h IN LISTS sanrl_fuzz_harnesses)
  set(corpus ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${h})
  set(regressions ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${h})
  set(dict ${CMAKE_CURRENT_SOURCE_DIR}/dict/${h}.dict)
  # A harness with no regressions yet has no directory, which libFuzzer would refuse.
  if(NOT EXISTS ${regressions})
    set(regressions)
  endif()
  if(SANRL_FUZZ)
    add_executable(fuzz_${h} ${h}_fuzz.cpp ${sanrl_fuzz_sources_${h}})
    target_link_libraries(fuzz_${h} PRIVATE ${sanrl_fuzz_libs_${h}} sanrl_options)
    target_link_options(fuzz_${h} PRIVATE -fsanitize=fuzzer)
    # libFuzzer writes new inputs into the working corpus only (fuzz_one.sh): the sources stay
    # as they are. It starts empty on every run, so that a run takes its 10 s whatever ran
    # before (fuzz/run.sh keeps its own, work/<h>).
    set(work ${CMAKE_CURRENT_BINARY_DIR}/ctest-work/${h})
    set(artifacts ${CMAKE_CURRENT_BINARY_DIR}/artifacts/${h})
    file(MAKE_DIRECTORY ${artifacts})
    add_test(NAME fuzz.${h}
             COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_one.sh --fresh $<TARGET_FILE:fuzz_${h}> ${work} ${artifacts}
                     ${sanrl_fuzz_time} ${dict} ${corpus} ${regressions}
             WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
    set_tests_properties(fuzz.${h} PROPERTIES LABELS fuzz TIMEOUT 120)
  elseif(SANRL_BUILD_TESTS)
    add_executable(fuzz_replay_${h} ${h}_fuzz.cpp replay_main.cpp ${sanrl_fuzz_sources_${h}})
    target_link_libraries(fuzz_replay_${h} PRIVATE ${sanrl_fuzz_libs_${h}} sanrl_options)
    add_test(NAME fuzz.replay.${h} COMMAND fuzz_replay_${h} ${regressions} ${corpus})
    set_tests_properties(fuzz.replay.${h} PROPERTIES TIMEOUT 60)
  endif()
endforeach()
