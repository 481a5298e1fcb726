# A project outside Metamer that uses its installed CMake package (tests/install/run.sh builds it
# against a temporary prefix; docs/install.md shows the same lines).
cmake_minimum_required(VERSION 3.18)
project(MetamerConsumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(Metamer 0.1 CONFIG REQUIRED)
add_executable(consumer main.cc)
# Metamer::plugins: the built-in mesh readers and shaders (object files, linked whole).
target_link_libraries(consumer PRIVATE Metamer::pipeline Metamer::plugins)
target_compile_definitions(consumer PRIVATE CONSUMER_HAS_PLUGINS=1)
