primer_add_library(study
  SOURCES results_store.cc runner.cc study_file.cc design_study.cc mpi_transport.cc
  PUBLIC_DEPS primer::common primer::design nlohmann_json::nlohmann_json)
# Distributed studies (mpirun -np N primer study ...) when MPI is found (Debian: libopenmpi-dev).
set(MPI_CXX_SKIP_MPICXX ON)
find_package(MPI COMPONENTS CXX)
if(MPI_CXX_FOUND)
  target_link_libraries(primer_study PRIVATE MPI::MPI_CXX)
  target_compile_definitions(primer_study PRIVATE PRIMER_HAVE_MPI)
endif()
add_feature_info(mpi MPI_CXX_FOUND "distributed design studies under mpirun (src/study)")
