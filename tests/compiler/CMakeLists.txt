kiln_add_test(test_compiler
    SOURCES test_scene_json.cpp test_mesh_import.cpp test_compile.cpp
    LIBS kiln_compiler)
kiln_add_test(test_bvh
    SOURCES test_bvh_build.cpp test_traversal.cpp
    LIBS kiln_compiler kiln_runtime_core)
kiln_find_openimageio() # the texture tests write PNG files
kiln_add_test(test_textures
    SOURCES test_textures.cpp
    LIBS kiln_compiler OpenImageIO::OpenImageIO)
