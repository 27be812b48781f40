find_package(GTest REQUIRED)
include(GoogleTest)

# kiln_add_test(NAME SOURCES src... LIBS lib...): one GoogleTest executable registered with ctest.
function(kiln_add_test name)
    cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
    add_executable(${name} ${ARG_SOURCES})
    target_link_libraries(${name} PRIVATE ${ARG_LIBS} kiln_test_support GTest::gtest GTest::gtest_main)
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)
endfunction()

add_library(kiln_test_support INTERFACE)
target_compile_definitions(kiln_test_support INTERFACE
    KILN_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    KILN_SHARED_ASSETS_DIR="${KILN_SHARED_ASSETS_DIR}"
    KILN_BINARY_DIR="${PROJECT_BINARY_DIR}")
target_link_libraries(kiln_test_support INTERFACE kiln_options)

add_subdirectory(format)
add_subdirectory(compiler)
add_subdirectory(runtime)
add_subdirectory(app)
add_subdirectory(headers)
add_subdirectory(cli)
add_subdirectory(fuzz)
