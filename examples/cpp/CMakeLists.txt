# A program of one's own that uses an installed afckf: configure with
#   cmake -S examples/cpp -B build-example -DCMAKE_PREFIX_PATH=<afckf's install prefix>
cmake_minimum_required(VERSION 3.20)
project(afckf_example LANGUAGES CXX)

find_package(afckf 0.1 REQUIRED COMPONENTS io)

add_executable(compare_filters compare_filters.cpp)
target_link_libraries(compare_filters PRIVATE afckf::filters afckf::io)
