# A program outside the project's build that uses the installed package, as a lab would:
# tests/CMakeLists.txt installs the build into a temporary prefix, then configures, builds
# and runs this against it (ctest -R consumer).
cmake_minimum_required(VERSION 3.25)
project(mocapnoise_consumer LANGUAGES CXX)

find_package(mocapnoise CONFIG REQUIRED)

add_executable(consumer consumer.cc)
target_link_libraries(consumer PRIVATE mocapnoise::core)
