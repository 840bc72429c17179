cmake_minimum_required(VERSION 3.15...3.30)
project(phyre_native LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_EXTENSIONS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

find_package(Python 3.11 COMPONENTS Interpreter Development.Module REQUIRED)
find_package(nanobind CONFIG REQUIRED)

# Box2D 2.3.2 from PyPI, compiled with PHYRE's flags (box2d/Box2D.cmake); a second extension built
# here links its own add_box2d_library() the same way.
include(box2d/Box2D.cmake)
add_box2d_library(box2d)

nanobind_add_module(_core NB_STATIC NOMINSIZE src/phyre_core.cpp)
target_compile_options(_core PRIVATE -ffp-contract=off)
target_link_libraries(_core PRIVATE box2d)
install(TARGETS _core LIBRARY DESTINATION phyre_native)

include(craft.cmake)
