# GPU tests: link only the runtime (no compiler libraries), so the binary runs on a bare GPU machine.
kiln_add_test(test_cuda_agreement
    SOURCES test_cuda_agreement.cpp test_cuda_trace.cpp
    LIBS kiln_runtime_cpu kiln_runtime_cuda kiln_runtime_host kiln_format_io kiln_trace_bench_core)
target_link_options(test_cuda_agreement PRIVATE -static-libstdc++ -static-libgcc)
