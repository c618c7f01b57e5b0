find_package(benchmark REQUIRED)

# navidrive_bench(<name> <libs...>): bench/<name>.cc -> build/bin/<name>.
function(navidrive_bench name)
  add_executable(${name} ${name}.cc)
  target_link_libraries(${name} PRIVATE ${ARGN} benchmark::benchmark)
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
endfunction()

navidrive_bench(shard_bench navidrive_shard)
# Benchmarks of domains that NAVIDRIVE_SKIP may leave out.
if(TARGET navidrive_action)
  navidrive_bench(action_bench navidrive_action)
endif()
if(TARGET navidrive_eval)
  navidrive_bench(eval_bench navidrive_eval)
endif()
# driver: training-step tokens/s + MFU, grammar mask (bench/driver_bench_vs_pytorch.sh: PyTorch peer)
# driver_train_step.cc times the Driver's training step: it reads the model layer, so takes torch.
if(TARGET navidrive_driver)
  find_package(Torch REQUIRED)
  add_executable(driver_bench driver_bench.cc driver_train_step.cc)
  target_include_directories(driver_bench SYSTEM PRIVATE ${TORCH_INCLUDE_DIRS})
  target_link_libraries(driver_bench PRIVATE navidrive_driver benchmark::benchmark ${TORCH_LIBRARIES})
  set_target_properties(driver_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
endif()
# navi: --backend openai requests/s vs concurrency against FakeOpenAiServer (200 ms replies), client
# CPU per request, image encoding throughput. Uses the test double and the clips builder of tests/.
if(TARGET navidrive_navi AND TARGET navidrive_test_common)
  find_package(OpenCV 4 REQUIRED COMPONENTS core imgcodecs imgproc)
  find_package(Threads REQUIRED)
  pkg_check_modules(NAVI_BENCH_HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
  add_executable(navi_bench navi_bench.cc ${CMAKE_SOURCE_DIR}/tests/navi/fake_openai_server.cc)
  target_include_directories(navi_bench PRIVATE ${CMAKE_SOURCE_DIR}/tests/navi)
  target_link_libraries(navi_bench PRIVATE navidrive_navi navidrive_test_common opencv_core opencv_imgcodecs
                        opencv_imgproc nlohmann_json::nlohmann_json PkgConfig::NAVI_BENCH_HTTPLIB Threads::Threads
                        benchmark::benchmark)
  set_target_properties(navi_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
endif()
