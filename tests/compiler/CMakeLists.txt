kiln_add_test(test_compiler
    SOURCES test_scene_json.cpp test_mesh_import.cpp test_compile.cpp test_gltf_materials.cpp
    LIBS kiln_compiler)
# Student-written course scenes (issue 15): aliases, --lenient, asset paths, and a corpus in each style.
kiln_add_test(test_scene_aliases
    SOURCES test_scene_aliases.cpp test_scene_corpus.cpp
    LIBS kiln_compiler)
# rect / plane / quad traced through the runtime's scene view (camera rays, no image).
kiln_add_test(test_scene_squares_trace
    SOURCES test_scene_squares_trace.cpp
    LIBS kiln_compiler kiln_runtime_core kiln_runtime_host)
kiln_add_test(test_bvh
    SOURCES test_bvh_build.cpp test_traversal.cpp test_bvh_builders.cpp test_task_queue.cpp
    LIBS kiln_compiler kiln_runtime_core)
kiln_find_openimageio() # the texture tests write PNG files
kiln_add_test(test_textures
    SOURCES test_textures.cpp test_image_bytes.cpp
    LIBS kiln_compiler OpenImageIO::OpenImageIO)
# glTF TEXCOORD_1 and KHR_materials_ior end to end: compiled files shaded through the scene view.
kiln_add_test(test_texcoord1
    SOURCES test_texcoord1.cpp
    LIBS kiln_compiler kiln_runtime_core kiln_runtime_host OpenImageIO::OpenImageIO)
# Environment maps and light tables baked by the compiler, and their validation.
kiln_add_test(test_compile_environment
    SOURCES test_environment.cpp
    LIBS kiln_compiler kiln_runtime_core)
# The legacy .txt scene reader (2012-2023 course scenes): base scenes, rules, errors, --to-json.
kiln_add_test(test_scene_txt
    SOURCES test_scene_txt.cpp
    LIBS kiln_compiler)
# Instancing in the compiler (issue 16): Blas + Instances from repeated meshes, glTF nodes and
# EXT_mesh_gpu_instancing, the INSTANCES extension, --instancing off, lights per instance.
kiln_add_test(test_compile_instancing
    SOURCES test_compile_instancing.cpp
    LIBS kiln_compiler)
# The compile cache (issue 18 part 2): checked entries, LRU eviction, byte-identical output with and
# without it, and edits that reuse what they did not touch.
kiln_add_test(test_compile_cache
    SOURCES test_compile_cache.cpp test_compile_cache_blas.cpp
    LIBS kiln_compiler)
# kiln-compile's operator new (large blocks as huge-page mappings), linked in as in the executable
# (not in sanitizer builds, which keep their own: compiler/CMakeLists.txt).
if(NOT KILN_SANITIZE AND NOT KILN_FUZZ)
    kiln_add_test(test_huge_page_heap
        SOURCES test_huge_page_heap.cpp ${PROJECT_SOURCE_DIR}/compiler/huge_page_heap.cpp)
endif()
