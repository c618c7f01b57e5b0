# eval: open-loop L2 metrics (every published convention, min-of-K and single), collision rate,
# bootstrap intervals, baselines, the importers (the paper's layout, other planners') and the report
# directory.
add_library(navidrive_eval STATIC metrics.cc baselines.cc collision.cc bootstrap.cc inputs.cc paper_import.cc
  planner_import.cc planner_parse.cc comfort.cc
  score_shard.cc report.cc report_score.cc report_dir.cc report_sanity.cc report_coverage.cc report_sections.cc report_table.cc write_json.cc write_markdown.cc
  write_html.cc write_figures.cc write_per_clip.cc write_summary.cc)
target_include_directories(navidrive_eval PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(navidrive_eval PUBLIC navidrive_clips_shard navidrive_shard PRIVATE navidrive_nusc navidrive_viz nlohmann_json::nlohmann_json)
