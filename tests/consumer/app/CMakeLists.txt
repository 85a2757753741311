cmake_minimum_required(VERSION 3.21)
project(miqd_consumer LANGUAGES CXX)
find_package(miqd CONFIG REQUIRED)
# One row of the composition matrix per translation unit (compose.hpp), so that they build
# in parallel and no one unit holds every instantiation.
add_executable(consumer_app main.cpp matrix_table.cpp plain_row.cpp batch_row.cpp batch_row_more.cpp
                            transition_row.cpp mujoco_row.cpp)
if(TARGET miqd::mujoco)
  target_link_libraries(consumer_app PRIVATE miqd::mujoco)
else()
  target_link_libraries(consumer_app PRIVATE miqd::miqd)
endif()
