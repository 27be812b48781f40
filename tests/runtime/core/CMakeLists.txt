kiln_add_test(test_runtime_core
    SOURCES test_sampling.cpp test_bsdf.cpp test_furnace.cpp test_texture.cpp test_pbr_ior.cpp test_uv_set1.cpp
            test_rough_dielectric.cpp test_aov_albedo.cpp test_math.cpp test_analytic_uv.cpp
            test_shading_shortcuts.cpp
    LIBS kiln_runtime_core)
# Environment maps and light sampling: the tables come from the compiler's bakers.
kiln_add_test(test_environment
    SOURCES test_environment.cpp test_light_sampling.cpp
    LIBS kiln_runtime_core kiln_compiler)
# The wide compressed BVH and the GPU trace layout: built by the compiler, traversed by runtime/core,
# against the binary tree and brute force; and the megakernel's path-regeneration loop.
kiln_add_test(test_traverse_wide
    SOURCES test_traverse_wide.cpp test_trace_bvh.cpp test_path_regeneration.cpp test_instancing.cpp
    LIBS kiln_runtime_core kiln_runtime_host kiln_compiler)
