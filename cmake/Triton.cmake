# Project-wide helpers: warnings and the link-graph rules (the autonomy never reaches the
# simulator; vehicle, simulator, gateway and ground code never reach each other).
include_guard(GLOBAL)

# Strict warnings for our own code. Generated and third-party headers are
# included as SYSTEM so they do not trip -Werror.
function(triton_strict target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Werror
                                           -Wshadow -Wnon-virtual-dtor -Wold-style-cast
                                           -Wcast-align -Woverloaded-virtual -Wnull-dereference)
  if(TRITON_SANITIZE)
    # GCC 12's flow analysis reports false positives in libstdc++ (std::regex,
    # std::function) once the sanitizers instrument the code.
    target_compile_options(${target} PRIVATE -Wno-maybe-uninitialized)
  endif()
endfunction()

# Register a target as part of the onboard autonomy (it must never link the sim).
function(triton_autonomy_target target)
  set_property(GLOBAL APPEND PROPERTY TRITON_AUTONOMY_TARGETS ${target})
  triton_domain(${target} vehicle)
endfunction()

# Register a target as code of one program: vehicle (autonomy targets are), sim, gateway or
# ground. Those depend on proto and shared only, never on each other; tools and tests that
# drive several of them (demo, campaign, benches of both link ends) are not registered.
function(triton_domain target domain)
  if(NOT domain MATCHES "^(vehicle|sim|gateway|ground)$")
    message(FATAL_ERROR "triton_domain(${target} ${domain}): domain must be vehicle, sim, gateway or ground")
  endif()
  set_property(TARGET ${target} PROPERTY TRITON_DOMAIN ${domain})
  set_property(GLOBAL APPEND PROPERTY TRITON_DOMAIN_TARGETS ${target})
endfunction()

# Register a target as simulator code (ground truth lives here).
function(triton_sim_target target)
  set_property(GLOBAL APPEND PROPERTY TRITON_SIM_TARGETS ${target})
endfunction()

# Collect every target reachable from `target` through LINK_LIBRARIES and
# INTERFACE_LINK_LIBRARIES into the variable named by `out`.
function(_triton_link_closure target out)
  set(seen "")
  set(todo ${target})
  while(todo)
    list(POP_FRONT todo t)
    if(t IN_LIST seen OR NOT TARGET ${t})
      continue()
    endif()
    list(APPEND seen ${t})
    get_target_property(type ${t} TYPE)
    set(deps "")
    if(NOT type STREQUAL "INTERFACE_LIBRARY")
      get_target_property(direct ${t} LINK_LIBRARIES)
      if(direct)
        list(APPEND deps ${direct})
      endif()
    endif()
    get_target_property(iface ${t} INTERFACE_LINK_LIBRARIES)
    if(iface)
      list(APPEND deps ${iface})
    endif()
    foreach(d IN LISTS deps)
      string(REGEX REPLACE "^\\$<LINK_ONLY:(.*)>$" "\\1" d "${d}")
      if(TARGET ${d})
        list(APPEND todo ${d})
      endif()
    endforeach()
  endwhile()
  set(${out} ${seen} PARENT_SCOPE)
endfunction()

# Fail the configure step if an autonomy target can reach a simulator target.
function(triton_check_link_graph)
  get_property(autonomy GLOBAL PROPERTY TRITON_AUTONOMY_TARGETS)
  get_property(sim GLOBAL PROPERTY TRITON_SIM_TARGETS)
  set(checked 0)
  foreach(a IN LISTS autonomy)
    _triton_link_closure(${a} closure)
    foreach(s IN LISTS sim)
      if(s IN_LIST closure)
        message(FATAL_ERROR "link graph: autonomy target '${a}' must not link simulator target '${s}' "
                            "(the vehicle never sees simulator ground truth; see docs/architecture.md)")
      endif()
    endforeach()
    math(EXPR checked "${checked} + 1")
  endforeach()
  message(STATUS "link graph: ${checked} autonomy target(s) checked, none reaches the simulator")
  get_property(registered GLOBAL PROPERTY TRITON_DOMAIN_TARGETS)
  set(checked 0)
  foreach(a IN LISTS registered)
    get_target_property(mine ${a} TRITON_DOMAIN)
    _triton_link_closure(${a} closure)
    foreach(d IN LISTS closure)
      get_target_property(theirs ${d} TRITON_DOMAIN)
      if(theirs AND NOT theirs STREQUAL mine)
        message(FATAL_ERROR "link graph: ${mine} target '${a}' must not link ${theirs} target '${d}' "
                            "(vehicle, simulator, gateway and ground depend on proto and shared only; "
                            "move what both need to shared/)")
      endif()
    endforeach()
    math(EXPR checked "${checked} + 1")
  endforeach()
  message(STATUS "link graph: ${checked} program target(s) checked, none reaches another program's code")
endfunction()

# A GoogleTest executable whose tests are registered with ctest.
#   triton_add_gtest(NAME LABELS unit SOURCES a.cpp b.cpp LIBS lib1 lib2 [TIMEOUT s])
include(GoogleTest)
function(triton_add_gtest name)
  cmake_parse_arguments(A "" "TIMEOUT" "LABELS;SOURCES;LIBS" ${ARGN})
  if(NOT A_LABELS)
    message(FATAL_ERROR "triton_add_gtest(${name}): LABELS is required (unit, integration or slow)")
  endif()
  if(NOT A_TIMEOUT)
    set(A_TIMEOUT 300)
  endif()
  add_executable(${name} ${A_SOURCES})
  target_link_libraries(${name} PRIVATE GTest::gtest GTest::gmock GTest::gtest_main
                                        triton_test_support ${A_LIBS})
  triton_strict(${name})
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  gtest_discover_tests(${name}
    PROPERTIES LABELS "${A_LABELS}" TIMEOUT ${A_TIMEOUT}
    DISCOVERY_TIMEOUT 60)
endfunction()
