# CRAFT's simulator (src/craft_core.cpp) on its own build of Box2D: the Box2D sources the PHYRE core
# compiles (box2d/Box2D.cmake: BOX2D_INCLUDE_DIR, PyPI's sdist), copied into the build tree with one
# setting changed, b2_maxPolygonVertices -> 128 (CRAFT's value: its circles are 128-gons). That
# constant sizes b2PolygonShape, so this build cannot share the PHYRE core's library; both are linked
# with hidden symbols into separate modules. -O2 without FMA contraction: CRAFT's Linux x86-64 build
# (SSE arithmetic, no contraction) gives the same results at -O2 and -O0.
include(box2d/Box2D.cmake)
set(CRAFT_BOX2D ${CMAKE_CURRENT_BINARY_DIR}/box2d_craft)
file(COPY ${BOX2D_INCLUDE_DIR}/Box2D DESTINATION ${CRAFT_BOX2D})
file(READ ${CRAFT_BOX2D}/Box2D/Common/b2Settings.h CRAFT_SETTINGS)
string(REGEX REPLACE "#define[ \t]+b2_maxPolygonVertices[ \t]+[0-9]+" "#define b2_maxPolygonVertices 128"
       CRAFT_SETTINGS_128 "${CRAFT_SETTINGS}")
if(CRAFT_SETTINGS_128 STREQUAL CRAFT_SETTINGS)
  message(FATAL_ERROR "b2_maxPolygonVertices not found in ${BOX2D_INCLUDE_DIR}/Box2D/Common/b2Settings.h")
endif()
file(WRITE ${CRAFT_BOX2D}/Box2D/Common/b2Settings.h "${CRAFT_SETTINGS_128}")
file(GLOB_RECURSE CRAFT_BOX2D_SOURCES LIST_DIRECTORIES false ${CRAFT_BOX2D}/Box2D/*.cpp)
list(FILTER CRAFT_BOX2D_SOURCES EXCLUDE REGEX "/Common/b2Timer\\.cpp$")
add_library(box2d_craft STATIC ${CRAFT_BOX2D_SOURCES} ${BOX2D_TIMER_STAND_IN})
target_include_directories(box2d_craft SYSTEM BEFORE PUBLIC ${CRAFT_BOX2D})
target_link_libraries(box2d_craft PUBLIC Python::Module)  # pybox2d's b2Settings.h includes Python.h
target_compile_features(box2d_craft PUBLIC cxx_std_17)
target_compile_options(box2d_craft PRIVATE -O2 -DNDEBUG -ffp-contract=off -fno-semantic-interposition -w)
set_target_properties(box2d_craft PROPERTIES POSITION_INDEPENDENT_CODE ON CXX_EXTENSIONS ON
                      CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)

nanobind_add_module(_craft_core NB_STATIC NOMINSIZE src/craft_core.cpp)
set_target_properties(_craft_core PROPERTIES OUTPUT_NAME _core
                      LIBRARY_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/craft_native)
target_compile_options(_craft_core PRIVATE -O2 -ffp-contract=off)
target_link_libraries(_craft_core PRIVATE box2d_craft)
install(TARGETS _craft_core LIBRARY DESTINATION craft_native)
