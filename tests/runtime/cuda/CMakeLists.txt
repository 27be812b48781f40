# GPU tests: link only the runtime and kiln-render's library (no compiler libraries), so the binary
# runs on a bare GPU machine. test_cuda_adaptive.cpp goes through kiln-render's backends and
# adaptive sampler (runtime/app).
kiln_add_test(test_cuda_agreement
    SOURCES test_cuda_agreement.cpp test_cuda_trace.cpp test_cuda_adaptive.cpp
    LIBS kiln_render_app kiln_runtime_cpu kiln_runtime_cuda kiln_runtime_host kiln_format_io kiln_trace_bench_core)
target_link_options(test_cuda_agreement PRIVATE -static-libstdc++ -static-libgcc)
