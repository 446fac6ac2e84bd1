# An offroad-bench controller plugin, built out of tree against an installed offroad:
#   cmake -S . -B build -DCMAKE_PREFIX_PATH=/path/to/offroad/prefix && cmake --build build
#   offroad eval --plugin build/libpure_pursuit.so --controller pure-pursuit --suite hybrid
cmake_minimum_required(VERSION 3.20)
project(pure_pursuit_plugin LANGUAGES CXX)

find_package(offroad 0.1 CONFIG REQUIRED)

# A MODULE library is made to be dlopen()ed; offroad::offroad brings the headers, C++20 and the
# library whose registry the plugin fills.
add_library(pure_pursuit MODULE pure_pursuit.cc)
target_link_libraries(pure_pursuit PRIVATE offroad::offroad)
