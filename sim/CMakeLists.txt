# trailsim_core: scenes, BVH, hash, rays, golden traversal (host side).
file(GLOB TRAILSIM_SIM_SOURCES CONFIGURE_DEPENDS
  ${CMAKE_CURRENT_SOURCE_DIR}/scene/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/bvh/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/hash/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/rays/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/golden/*.cpp)
add_library(trailsim_core STATIC ${TRAILSIM_SIM_SOURCES})
target_include_directories(trailsim_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_SOURCE_DIR})
target_link_libraries(trailsim_core PUBLIC embree TinyGLTF::TinyGLTF tinyobjloader::tinyobjloader
  glm::glm nlohmann_json::nlohmann_json fmt::fmt Threads::Threads)
