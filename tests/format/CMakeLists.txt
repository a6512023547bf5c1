# Formatting, the static checks and the link-graph rule are part of the suite.
add_test(NAME format.check COMMAND ${PROJECT_SOURCE_DIR}/tools/format.sh)
set_tests_properties(format.check PROPERTIES LABELS unit)
# clang-tidy (.clang-tidy) on the component libraries, from this build's compile commands
# (tools/tidy.sh --all: every source). Two jobs: CI has two cores.
add_test(NAME tidy.check
         COMMAND ${PROJECT_SOURCE_DIR}/tools/tidy.sh --build ${CMAKE_BINARY_DIR} --jobs 2)
set_tests_properties(tidy.check PROPERTIES LABELS unit TIMEOUT 1200 PROCESSORS 2)

# The link-graph checks must be able to fail: configure a tiny project that breaks a rule
# and expect the error.
function(triton_linkgraph_probe name case expect)
  add_test(NAME linkgraph.${name}
           COMMAND ${CMAKE_COMMAND} -DSOURCE=${CMAKE_CURRENT_SOURCE_DIR}/linkgraph
                   -DBINARY=${CMAKE_CURRENT_BINARY_DIR}/linkgraph-probe-${case} -DCASE=${case}
                   "-DEXPECT=${expect}" -DMODULE_DIR=${PROJECT_SOURCE_DIR}/cmake
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_linkgraph_failure.cmake)
  set_tests_properties(linkgraph.${name} PROPERTIES LABELS unit)
endfunction()
triton_linkgraph_probe(rejects_autonomy_linking_sim sim
                       "autonomy target 'fake_autonomy' must not link simulator target 'fake_sim'")
triton_linkgraph_probe(rejects_gateway_linking_vehicle domain
                       "gateway target 'fake_gateway' must not link vehicle target 'fake_vehicle'")
