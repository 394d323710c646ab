add_library(primer_test_support derivative_check.cc)
add_library(primer::test_support ALIAS primer_test_support)
target_include_directories(primer_test_support PUBLIC "${PROJECT_SOURCE_DIR}/tests")
target_link_libraries(primer_test_support PUBLIC primer::common GTest::gtest)
primer_configure_target(primer_test_support)

# Counts malloc/realloc in a test binary (allocation_counter.h): linking this library wraps both
# symbols for the whole executable.
add_library(primer_test_allocation_counter STATIC allocation_counter.cc)
add_library(primer::test_allocation_counter ALIAS primer_test_allocation_counter)
target_include_directories(primer_test_allocation_counter PUBLIC "${PROJECT_SOURCE_DIR}/tests")
target_link_libraries(primer_test_allocation_counter PUBLIC Eigen3::Eigen)
target_link_options(primer_test_allocation_counter INTERFACE "LINKER:--wrap=malloc"
                    "LINKER:--wrap=realloc")
primer_configure_target(primer_test_allocation_counter)
if(PRIMER_CHECK_MALLOC)
  target_compile_definitions(primer_test_allocation_counter PRIVATE EIGEN_RUNTIME_NO_MALLOC
                             PRIMER_CHECK_MALLOC)
endif()
