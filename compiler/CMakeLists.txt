# The compiler library: front ends (course JSON, glTF, OBJ, PLY), BVH builder, emitter.
find_package(nlohmann_json REQUIRED)
find_package(glm REQUIRED)
find_package(tinyobjloader REQUIRED)
find_package(TinyGLTF REQUIRED)
find_package(CLI11 REQUIRED)

add_library(kiln_compiler STATIC
    bvh_builder.cpp
    compile.cpp
    emit.cpp
    mesh_gltf.cpp
    mesh_import.cpp
    mesh_obj.cpp
    mesh_ply.cpp
    scene_json.cpp
)
target_link_libraries(kiln_compiler
    PUBLIC kiln_format_io kiln_format
    PRIVATE nlohmann_json::nlohmann_json glm::glm tinyobjloader::tinyobjloader TinyGLTF::TinyGLTF Threads::Threads)

add_executable(kiln-compile main.cpp)
target_link_libraries(kiln-compile PRIVATE kiln_compiler CLI11::CLI11)
