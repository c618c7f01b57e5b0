# action: the unicycle kinematic model, its Jacobians, and the (acceleration, curvature) fits.
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
# SuiteSparse on Debian 12 ships no CMake config.
find_path(CHOLMOD_INCLUDE_DIR cholmod.h PATH_SUFFIXES suitesparse REQUIRED)
find_library(CHOLMOD_LIBRARY cholmod REQUIRED)
find_library(SUITESPARSECONFIG_LIBRARY suitesparseconfig REQUIRED)

add_library(navidrive_action STATIC
  ${CMAKE_CURRENT_SOURCE_DIR}/kinematics.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/fit.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/sparse_fit.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/metrics.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/action_fit.cc)
target_include_directories(navidrive_action PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..
  PRIVATE ${CHOLMOD_INCLUDE_DIR})
target_link_libraries(navidrive_action PUBLIC navidrive_clips_shard navidrive_shard Eigen3::Eigen
  PRIVATE ${CHOLMOD_LIBRARY} ${SUITESPARSECONFIG_LIBRARY} nlohmann_json::nlohmann_json)

