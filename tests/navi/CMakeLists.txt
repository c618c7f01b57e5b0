find_package(OpenCV 4 REQUIRED COMPONENTS core imgcodecs imgproc)
find_package(Threads REQUIRED)
# Debian builds cpp-httplib as a shared library (CPPHTTPLIB_SPLIT): link it through pkg-config.
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
navidrive_test(navi_test SOURCES navi_test.cc
               LIBS navidrive_navi navidrive_clip navidrive_release opencv_core opencv_imgcodecs opencv_imgproc
                    nlohmann_json::nlohmann_json)
navidrive_test(navi_openai_test SOURCES openai_test.cc fake_openai_server.cc
               LIBS navidrive_navi opencv_core opencv_imgcodecs opencv_imgproc nlohmann_json::nlohmann_json
                    PkgConfig::HTTPLIB Threads::Threads)
# The resume test runs navi-gen as a child process.
if(TARGET navi-gen)
  add_dependencies(navi_openai_test navi-gen)
endif()
