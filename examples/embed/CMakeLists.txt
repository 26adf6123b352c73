# A program that embeds atdrive through its installed CMake package.
cmake_minimum_required(VERSION 3.20)
project(atdrive_embed LANGUAGES C)
find_package(atdrive 0.1 REQUIRED)
add_executable(embed embed.c)
target_link_libraries(embed PRIVATE atdrive::atdrive)
