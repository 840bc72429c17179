cmake_minimum_required(VERSION 3.15...3.30)
project(phyre_native LANGUAGES CXX)

# Box2D compiled as PHYRE compiles it (Release: -O3 -DNDEBUG, gnu++17, position independent), so the
# same floating-point operations run. No FMA contraction on any platform: PHYRE's x86-64 build has none.
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_EXTENSIONS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

# Hidden symbols let the compiler call and inline Box2D's functions directly (no interposition);
# on x86-64 (SSE arithmetic, no contraction) that changes no result.
file(GLOB_RECURSE BOX2D_SOURCES CONFIGURE_DEPENDS third_party/Box2D/Box2D/Box2D/*.cpp)
add_library(box2d STATIC ${BOX2D_SOURCES} src/b2_timer_off.cpp)
target_include_directories(box2d PUBLIC third_party/Box2D/Box2D)
target_compile_options(box2d PRIVATE -include cstdio -ffp-contract=off -fno-semantic-interposition -w)
set_target_properties(box2d PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)

find_package(Python 3.11 COMPONENTS Interpreter Development.Module REQUIRED)
find_package(nanobind CONFIG REQUIRED)
nanobind_add_module(_core NB_STATIC NOMINSIZE src/phyre_core.cpp)
target_compile_options(_core PRIVATE -ffp-contract=off)
target_link_libraries(_core PRIVATE box2d)
install(TARGETS _core LIBRARY DESTINATION phyre_native)

include(craft.cmake)
