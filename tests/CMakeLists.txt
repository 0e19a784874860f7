include(GoogleTest)

# Helpers shared by both test binaries (temporary folders, fixtures, a scripted HTTP server).
file(GLOB TSRL_TEST_SUPPORT_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/support/*.cpp)
add_library(tsrl_test_support STATIC ${TSRL_TEST_SUPPORT_SOURCES})
target_include_directories(tsrl_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(tsrl_test_support PUBLIC tsrl_core GTest::gtest)
target_compile_definitions(tsrl_test_support PUBLIC
  TSRL_SOURCE_DIR="${CMAKE_SOURCE_DIR}" TSRL_BINARY_DIR="${CMAKE_BINARY_DIR}")

# Fast torch-free tests: one ctest entry per case.
file(GLOB_RECURSE TSRL_CORE_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/core/*.cpp)
add_executable(tsrl_core_tests ${TSRL_CORE_TEST_SOURCES})
target_include_directories(tsrl_core_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(tsrl_core_tests PRIVATE tsrl_test_support GTest::gtest_main GTest::gmock)
add_dependencies(tsrl_core_tests tsrl)
gtest_discover_tests(tsrl_core_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)

if(TSRL_WITH_TORCH)
  # A process linked to libtorch pays ~1 s of start-up, so the torch tests are not one entry per
  # case: one entry per test suite (the suites are read from the sources), so a slow or hanging
  # test is visible by name and the entries run in parallel.
  file(GLOB_RECURSE TSRL_LEARN_TEST_SOURCES CONFIGURE_DEPENDS
       ${CMAKE_CURRENT_SOURCE_DIR}/learn/*.cpp)
  if(TSRL_LEARN_TEST_SOURCES)
    add_executable(tsrl_learn_tests ${TSRL_LEARN_TEST_SOURCES})
    target_include_directories(tsrl_learn_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
    target_link_libraries(tsrl_learn_tests PRIVATE tsrl_learn tsrl_test_support GTest::gtest_main
                          GTest::gmock)
    add_dependencies(tsrl_learn_tests tsrl)
    if(TSRL_PRECOMPILE_TORCH)
      target_precompile_headers(tsrl_learn_tests REUSE_FROM tsrl_learn)
    endif()
    set(TSRL_LEARN_SUITES)
    foreach(source ${TSRL_LEARN_TEST_SOURCES})
      file(STRINGS ${source} lines REGEX "^TEST(_F|_P)?\\(")
      foreach(line ${lines})
        string(REGEX REPLACE "^TEST(_F|_P)?\\(([A-Za-z0-9_]+),.*" "\\2" suite "${line}")
        list(APPEND TSRL_LEARN_SUITES ${suite})
      endforeach()
    endforeach()
    list(REMOVE_DUPLICATES TSRL_LEARN_SUITES)
    foreach(suite ${TSRL_LEARN_SUITES})
      add_test(NAME learn.${suite} COMMAND tsrl_learn_tests --gtest_filter=${suite}.*:*/${suite}.*)
      set_tests_properties(learn.${suite} PROPERTIES TIMEOUT 600 ENVIRONMENT TSRL_QUIET=1)
    endforeach()
  endif()
endif()

# The figure scripts (experiments/plots) and experiments/scripts/figures.sh, under Debian's
# python3, which has matplotlib (a python3 earlier on PATH may not); without matplotlib the
# tests skip themselves. Two entries, one per test class, so that ctest -j runs them in parallel.
find_program(TSRL_SYSTEM_PYTHON python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(TSRL_SYSTEM_PYTHON)
  foreach(test_class FiguresScriptTest PlotScriptsTest)
    add_test(NAME plots.${test_class}
             COMMAND ${TSRL_SYSTEM_PYTHON} -m unittest -v test_plots.${test_class}
             WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/plots)
    set_tests_properties(plots.${test_class} PROPERTIES TIMEOUT 300
                         ENVIRONMENT PYTHONDONTWRITEBYTECODE=1
                         SKIP_REGULAR_EXPRESSION "OK \\(skipped=")
  endforeach()
endif()

# The Python module (apps/python, docs/python.md) under Debian's pytest, against the built tsrl
# and build/python; one entry per test file.
if(TSRL_BUILD_PYTHON AND TSRL_SYSTEM_PYTHON)
  foreach(test_file test_tsrl test_parity test_ppo_example)
    add_test(NAME python.${test_file}
             COMMAND ${TSRL_SYSTEM_PYTHON} -m pytest -q -p no:cacheprovider
                     ${CMAKE_CURRENT_SOURCE_DIR}/python/${test_file}.py)
    set_tests_properties(python.${test_file} PROPERTIES TIMEOUT 600
                         ENVIRONMENT "PYTHONDONTWRITEBYTECODE=1;PYTHONPATH=${CMAKE_BINARY_DIR}/python;TSRL_BUILD=${CMAKE_BINARY_DIR};TSRL_SOURCE=${CMAKE_SOURCE_DIR}"
                         SKIP_REGULAR_EXPRESSION "\n[0-9]+ skipped in ")
  endforeach()
endif()

# experiments/scripts/paper.sh at its smoke budget end to end (both cities, two cells at a time,
# so it holds two of ctest's slots), its Slurm chain against a stand-in sbatch, and bad usage
# (test_paper.py); paper_md.py on folders made by hand (test_paper_md.py).
# Every `class Paper...Test(` of each file is a test, read from the file so that a new class
# is never left out of ctest (editing the file reconfigures).
if(TSRL_SYSTEM_PYTHON)
  foreach(test_file test_paper test_paper_md)
    set(paper_tests_py ${CMAKE_CURRENT_SOURCE_DIR}/scripts/${test_file}.py)
    set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${paper_tests_py})
    file(STRINGS ${paper_tests_py} paper_test_classes REGEX "^class Paper[A-Za-z]*Test\\(")
    list(TRANSFORM paper_test_classes REPLACE "^class (Paper[A-Za-z]*Test)\\(.*$" "\\1")
    foreach(test_class ${paper_test_classes})
      add_test(NAME scripts.${test_class}
               COMMAND ${TSRL_SYSTEM_PYTHON} -m unittest -v ${test_file}.${test_class}
               WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/scripts)
      set_tests_properties(scripts.${test_class} PROPERTIES TIMEOUT 600
                           ENVIRONMENT "PYTHONDONTWRITEBYTECODE=1;TSRL_BUILD=${CMAKE_BINARY_DIR}"
                           SKIP_REGULAR_EXPRESSION "OK \\(skipped=")
    endforeach()
  endforeach()
  set_tests_properties(scripts.PaperSmokeTest PROPERTIES PROCESSORS 2 COST 1000)  # start it first
endif()
