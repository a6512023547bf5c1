# triton_geometry: angle wrapping, ZYX rotations and Euler angles, skew (header-only, Eigen).
add_library(triton_geometry INTERFACE)
target_include_directories(triton_geometry INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(triton_geometry INTERFACE Eigen3::Eigen)
