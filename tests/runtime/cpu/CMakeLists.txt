# The image writer alone (no integrator needed).
kiln_add_test(test_image_writer
    SOURCES test_image_writer.cpp
    LIBS kiln_render_app kiln_image)

# The CPU backend end to end: compiles seed scenes, renders them, compares with the reference.
kiln_add_test(test_runtime_cpu
    SOURCES test_cpu_render.cpp test_reference_image.cpp
    LIBS kiln_runtime_cpu kiln_runtime_host kiln_image kiln_compiler)
