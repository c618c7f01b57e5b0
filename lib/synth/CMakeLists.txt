# synth: nusc-synth, complete synthetic nuScenes v1.0 dataroots for fixtures and benchmarks.
find_package(OpenCV 4 REQUIRED COMPONENTS core imgcodecs imgproc)
add_library(navidrive_synth STATIC synth.cc scenario.cc render.cc traffic_lights.cc)
target_include_directories(navidrive_synth PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(navidrive_synth PUBLIC navidrive_util PRIVATE navidrive_nusc opencv_core opencv_imgcodecs opencv_imgproc)
