add_subdirectory(support)

# Test suites. Labels: unit, integration, slow (slow is outside the default run).
foreach(sub shared proto format acoustic gateway ground system sim nav health perception
            calibration control docking arm mission autonomy link fuzz)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${sub}/CMakeLists.txt)
    add_subdirectory(${sub})
  endif()
endforeach()
