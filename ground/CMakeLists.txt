# Surface clients: triton-ctl (command line) and the Qt console triton-ground.
add_executable(triton-ctl ctl/triton_ctl.cpp)
target_link_libraries(triton-ctl PRIVATE triton_shared)
triton_strict(triton-ctl)
triton_domain(triton-ctl ground)

if(Qt5Widgets_FOUND AND Qt5Charts_FOUND)
  add_subdirectory(console)
else()
  message(STATUS "Qt5 Widgets/Charts not found: triton-ground is not built")
endif()
