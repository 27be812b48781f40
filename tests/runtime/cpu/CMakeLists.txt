kiln_add_test(test_runtime_cpu
    SOURCES test_cpu_render.cpp test_reference_image.cpp
    LIBS kiln_runtime_cpu kiln_compiler)
