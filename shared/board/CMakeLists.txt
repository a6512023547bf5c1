# triton_board: calibration boards (geometry and printed image), shared by the calibration
# tools on the vehicle side and the simulator that renders them.
add_library(triton_board STATIC src/board.cpp)
target_include_directories(triton_board PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_include_directories(triton_board SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
target_link_libraries(triton_board PUBLIC triton_proto opencv_core opencv_imgproc opencv_aruco)
triton_strict(triton_board)
