primer_add_library(study
  SOURCES results_store.cc runner.cc study_file.cc
  PUBLIC_DEPS primer::common nlohmann_json::nlohmann_json)
