# navsafe::ros2 — the ROS 2 bridge (docs/ros2.md): a real-time server's
# robots as ROS 2 topics through navsafe::client and the ROS 2 message types
# of navsafe::ros2_idl. navsafe-ros2-bridge is its process.
add_library(navsafe_ros2 STATIC src/convert.cpp src/bridge.cpp)
add_library(navsafe::ros2 ALIAS navsafe_ros2)
target_include_directories(navsafe_ros2 PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(navsafe_ros2 PUBLIC navsafe::client navsafe::ros2_idl navsafe::idl
                      spdlog::spdlog Threads::Threads)
target_compile_options(navsafe_ros2 PRIVATE ${NAVSAFE_WARNINGS})

add_executable(navsafe-ros2-bridge ${CMAKE_CURRENT_SOURCE_DIR}/../tools/ros2_bridge_main.cpp)
target_link_libraries(navsafe-ros2-bridge PRIVATE navsafe::ros2 navsafe::cli)
target_compile_options(navsafe-ros2-bridge PRIVATE ${NAVSAFE_WARNINGS})
