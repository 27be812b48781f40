# The image writer alone (no integrator needed).
kiln_add_test(test_image_writer
    SOURCES test_image_writer.cpp
    LIBS kiln_render_app kiln_image)

# The CPU backend end to end: compiles seed scenes, renders them, compares with the reference.
kiln_add_test(test_runtime_cpu
    SOURCES test_cpu_render.cpp test_reference_image.cpp test_gltf_models.cpp
    LIBS kiln_runtime_cpu kiln_runtime_host kiln_image kiln_compiler)
# Next-event estimation + MIS against BSDF sampling, environment furnace and rotation.
kiln_add_test(test_nee
    SOURCES test_nee.cpp
    LIBS kiln_runtime_core kiln_runtime_cpu kiln_runtime_host kiln_compiler kiln_image)
# Checkpoints: resumed renders bit-identical, refusals, damaged files (runtime/app/checkpoint.h).
kiln_add_test(test_checkpoint
    SOURCES test_checkpoint.cpp
    LIBS kiln_render_app)
# Instancing end to end: an instanced scene against the same scene flattened (first hits, means).
kiln_add_test(test_instanced_render
    SOURCES test_instanced_render.cpp
    LIBS kiln_runtime_core kiln_runtime_cpu kiln_runtime_host kiln_compiler kiln_image)
# The CPU wide BVH (runtime/cpu/cpu_bvh.h): scalar and AVX2 traversal against the reference, and
# the rendered image against the reference traversal's.
kiln_add_test(test_cpu_wide_bvh
    SOURCES test_cpu_wide_bvh.cpp
    LIBS kiln_runtime_core kiln_runtime_cpu kiln_runtime_host kiln_compiler kiln_image)
