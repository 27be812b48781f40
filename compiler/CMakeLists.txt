# The compiler library: front ends (course JSON, glTF, OBJ, PLY), BVH builder, emitter.
find_package(nlohmann_json REQUIRED)
find_package(glm REQUIRED)
find_package(tinyobjloader REQUIRED)
find_package(TinyGLTF REQUIRED)
find_package(CLI11 REQUIRED)
# Debian's OpenImageIO config lists /usr/include/opencv4 even when OpenCV's headers are not
# installed; CMake rejects non-existent interface include paths, so keep only the existing ones.
# A function (CMake commands are global) so tests that write images can find OIIO the same way.
function(kiln_find_openimageio)
    find_package(OpenImageIO REQUIRED)
    foreach(_kiln_prop INTERFACE_INCLUDE_DIRECTORIES INTERFACE_SYSTEM_INCLUDE_DIRECTORIES)
        get_target_property(_kiln_dirs OpenImageIO::OpenImageIO ${_kiln_prop})
        if(_kiln_dirs)
            set(_kiln_kept "")
            foreach(_kiln_dir IN LISTS _kiln_dirs)
                if(EXISTS "${_kiln_dir}")
                    list(APPEND _kiln_kept "${_kiln_dir}")
                endif()
            endforeach()
            set_target_properties(OpenImageIO::OpenImageIO PROPERTIES ${_kiln_prop} "${_kiln_kept}")
        endif()
    endforeach()
endfunction()
kiln_find_openimageio() # textures: decoding and mip filtering (compiler only, never the runtime)

set(KILN_COMPILER_SOURCES
    bvh_builder.cpp
    bvh_sbvh.cpp
    bvh_trace_layout.cpp
    bvh_wide.cpp
    compile.cpp
    compile_cache.cpp
    compile_cache_products.cpp
    emit.cpp
    emit_instances.cpp
    environment_import.cpp
    gltf_textures.cpp
    image_bytes.cpp
    instancing.cpp
    light_tables.cpp
    mesh_gltf.cpp
    mesh_import.cpp
    mesh_tangents.cpp
    mesh_obj.cpp
    mesh_ply.cpp
    scene_json.cpp
    scene_materials.cpp
    scene_paths.cpp
    scene_txt.cpp
    scene_txt_convert.cpp
    scene_txt_lines.cpp
    scene_txt_material.cpp
    texture_import.cpp
    texture_mips.cpp
)
set(KILN_COMPILER_DEPS nlohmann_json::nlohmann_json glm::glm tinyobjloader::tinyobjloader TinyGLTF::TinyGLTF
    Threads::Threads)

add_library(kiln_compiler STATIC ${KILN_COMPILER_SOURCES} image_decode_oiio.cpp)
target_link_libraries(kiln_compiler PUBLIC kiln_format_io kiln_format
    PRIVATE ${KILN_COMPILER_DEPS} OpenImageIO::OpenImageIO)

add_executable(kiln-compile main.cpp compile_summary.cpp)
target_link_libraries(kiln-compile PRIVATE kiln_compiler CLI11::CLI11 nlohmann_json::nlohmann_json)

# kiln-compile-lite: the same compiler without OpenImageIO (geometry-only scenes), small enough to
# bundle for a bare GPU machine (scripts/bundle.sh). Built on request only.
add_library(kiln_compiler_lite STATIC EXCLUDE_FROM_ALL ${KILN_COMPILER_SOURCES} image_decode_none.cpp)
target_link_libraries(kiln_compiler_lite PUBLIC kiln_format_io kiln_format PRIVATE ${KILN_COMPILER_DEPS})
add_executable(kiln-compile-lite EXCLUDE_FROM_ALL main.cpp compile_summary.cpp)
target_link_libraries(kiln-compile-lite PRIVATE kiln_compiler_lite CLI11::CLI11 nlohmann_json::nlohmann_json)
