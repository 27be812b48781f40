# kiln-render: map, validate, render, write. Links only the runtime, format, zstd and the image
# writer; libstdc++ and libgcc statically so it runs on a bare machine.
find_package(CLI11 REQUIRED)

# The commit kiln-render was built from (kiln:commit, --version), refreshed at every build.
set(KILN_COMMIT_HEADER "${CMAKE_CURRENT_BINARY_DIR}/generated/kiln_commit.h")
add_custom_target(kiln_commit_id
    COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DOUT=${KILN_COMMIT_HEADER}
            -P ${CMAKE_CURRENT_SOURCE_DIR}/commit_id.cmake
    BYPRODUCTS ${KILN_COMMIT_HEADER}
    COMMENT "kiln-render: commit id")

# Output assembly, progress and statistics, apart from main() so the tests can use them.
add_library(kiln_render_app STATIC
    adaptive.cpp
    checkpoint.cpp
    outputs.cpp
    progress.cpp
    stats.cpp
    backend.cpp
    environment_choice.cpp
    accumulation.cpp
    multi_device.cpp
    option_checks.cpp
    memory_check.cpp
    output_paths.cpp
    render_options.cpp
    build_info.cpp
    tev_protocol.cpp
    display_client.cpp
)
target_link_libraries(kiln_render_app PUBLIC kiln_runtime_host kiln_runtime_cpu kiln_runtime_cuda kiln_image kiln_format_io
                                      PRIVATE CLI11::CLI11 Threads::Threads)
add_dependencies(kiln_render_app kiln_commit_id)
# The stopping rule must round as the CUDA decision kernels do (runtime/core/adaptive_rule.h): no
# fused multiply-adds even where the compiler targets FMA.
set_source_files_properties(adaptive.cpp PROPERTIES COMPILE_OPTIONS "-ffp-contract=off")
target_include_directories(kiln_render_app PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)

add_executable(kiln-render render_main.cpp render_group_single.cpp)
target_link_libraries(kiln-render PRIVATE kiln_render_app kiln_runtime_cpu kiln_runtime_host
                                          kiln_image kiln_format_io CLI11::CLI11 Threads::Threads)
target_link_options(kiln-render PRIVATE -static-libstdc++ -static-libgcc)

# kiln-render-mpi (docs/multi-gpu.md): the same main() over the ranks of an MPI job. Optional:
# KILN_MPI=AUTO builds it when find_package(MPI) finds one, ON requires it, OFF skips it. kiln-render
# itself never links MPI (the bare GPU machine has none).
set(KILN_MPI AUTO CACHE STRING "Build kiln-render-mpi: AUTO (when MPI is found), ON or OFF")
set_property(CACHE KILN_MPI PROPERTY STRINGS AUTO ON OFF)
if(NOT KILN_MPI STREQUAL "OFF")
    if(KILN_MPI STREQUAL "ON")
        find_package(MPI REQUIRED COMPONENTS C)
    else()
        find_package(MPI QUIET COMPONENTS C)
    endif()
    if(MPI_C_FOUND)
        add_executable(kiln-render-mpi render_main.cpp render_group_mpi.cpp mpi_backend.cpp mpi_protocol.cpp)
        target_link_libraries(kiln-render-mpi PRIVATE kiln_render_app kiln_runtime_cpu kiln_runtime_host
                                                      kiln_image kiln_format_io CLI11::CLI11 Threads::Threads
                                                      MPI::MPI_C)
        target_link_options(kiln-render-mpi PRIVATE -static-libstdc++ -static-libgcc)
        # The C API only: no deprecated C++ bindings (Open MPI, MPICH).
        target_compile_definitions(kiln-render-mpi PRIVATE OMPI_SKIP_MPICXX=1 MPICH_SKIP_MPICXX=1)
    endif()
endif()
if(TARGET kiln-render-mpi)
    message(STATUS "Kiln: kiln-render-mpi ON (KILN_MPI=${KILN_MPI}, ${MPI_C_LIBRARIES})")
else()
    message(STATUS "Kiln: kiln-render-mpi OFF (KILN_MPI=${KILN_MPI})")
endif()
