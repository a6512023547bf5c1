# Onboard autonomy. Each subfolder is a library with no I/O in its core;
# vehicle/apps holds the thin node shells. vehicle/sim is the simulator:
# autonomy targets never link it (checked by triton_check_link_graph).
foreach(sub mission nav health perception calibration control docking arm autonomy link sim apps)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${sub}/CMakeLists.txt)
    add_subdirectory(${sub})
  endif()
endforeach()
