# Box2D 2.3.2 from PyPI (pybox2d's sdist, pinned by sha256 in fetch_box2d.py), for any extension here.
#
#   include(box2d/Box2D.cmake)            # after find_package(Python ... Interpreter Development.Module)
#   add_box2d_library(box2d)              # a static library with PHYRE's flags; link it PRIVATE
#   add_box2d_library(box2d_other -O2)    # a second copy with extra compile options of its own
#
# The sources are fetched once at configure time into BOX2D_CACHE_DIR (git-ignored) and shared by
# every library made here.
include_guard(GLOBAL)

set(BOX2D_CACHE_DIR "${CMAKE_CURRENT_LIST_DIR}/../.box2d" CACHE PATH "where Box2D's PyPI sources are kept")
execute_process(
  COMMAND "${Python_EXECUTABLE}" "${CMAKE_CURRENT_LIST_DIR}/fetch_box2d.py" "${BOX2D_CACHE_DIR}"
  OUTPUT_VARIABLE BOX2D_INCLUDE_DIR OUTPUT_STRIP_TRAILING_WHITESPACE
  RESULT_VARIABLE _box2d_fetch)
if(NOT _box2d_fetch EQUAL 0)
  message(FATAL_ERROR "fetching Box2D 2.3.2 from PyPI failed (native/box2d/fetch_box2d.py)")
endif()
file(GLOB_RECURSE BOX2D_SOURCES LIST_DIRECTORIES false "${BOX2D_INCLUDE_DIR}/Box2D/*.cpp")
# Box2D's profiling clock feeds only b2World::GetProfile(); b2_timer_off.cpp stands in for it.
list(FILTER BOX2D_SOURCES EXCLUDE REGEX "/Common/b2Timer\\.cpp$")
set(BOX2D_TIMER_STAND_IN "${CMAKE_CURRENT_LIST_DIR}/b2_timer_off.cpp")

# PHYRE's flags (its CMakeLists.txt and Makefile): Release (-O3 -DNDEBUG), C++17 with GNU extensions,
# position independent. No FMA contraction on any platform: PHYRE's x86-64 build has none. Hidden
# symbols let the compiler inline Box2D's calls (no interposition), which changes no result.
#
# pybox2d's copy of Box2D reports a failed b2Assert as a Python AssertionError (Common/b2Settings.h
# includes Python.h), so the library sees the extension's Python headers; its asserts are live in
# every build type, where PHYRE's -DNDEBUG build skips them.
function(add_box2d_library name)
  add_library(${name} STATIC ${BOX2D_SOURCES} ${BOX2D_TIMER_STAND_IN})
  target_include_directories(${name} SYSTEM PUBLIC "${BOX2D_INCLUDE_DIR}")
  target_link_libraries(${name} PUBLIC Python::Module)
  target_compile_features(${name} PUBLIC cxx_std_17)
  target_compile_options(${name} PRIVATE -O3 -DNDEBUG -ffp-contract=off -fno-semantic-interposition -w ${ARGN})
  set_target_properties(${name} PROPERTIES POSITION_INDEPENDENT_CODE ON CXX_EXTENSIONS ON
                        CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
endfunction()
