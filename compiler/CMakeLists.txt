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
    blas_sections.cpp
    bvh_builder.cpp
    bvh_sbvh.cpp
    bvh_trace_layout.cpp
    bvh_wide.cpp
    compile.cpp
    compile_cache.cpp
    compile_cache_blas.cpp
    compile_cache_products.cpp
    emit.cpp
    emit_instances.cpp
    environment_import.cpp
    gltf_geometry.cpp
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

# The compiler's code once, as objects, then three libraries that differ only in the image decoder
# (compiler/image_decode.h): kiln_compiler links OpenImageIO (tests, tools, fuzz targets),
# kiln_compiler_plugin loads it from libkiln_image_oiio.so on first use (kiln-compile), and
# kiln_compiler_lite has none (kiln-compile-lite).
add_library(kiln_compiler_objects OBJECT ${KILN_COMPILER_SOURCES})
target_link_libraries(kiln_compiler_objects PUBLIC kiln_format_io kiln_format PRIVATE ${KILN_COMPILER_DEPS})
function(kiln_compiler_variant name decoder)
    add_library(${name} STATIC ${ARGN} $<TARGET_OBJECTS:kiln_compiler_objects> ${decoder})
    target_link_libraries(${name} PUBLIC kiln_format_io kiln_format PRIVATE ${KILN_COMPILER_DEPS})
endfunction()
kiln_compiler_variant(kiln_compiler image_decode_oiio.cpp)
target_link_libraries(kiln_compiler PRIVATE OpenImageIO::OpenImageIO)
kiln_compiler_variant(kiln_compiler_plugin image_decode_plugin.cpp)
target_link_libraries(kiln_compiler_plugin PRIVATE ${CMAKE_DL_LIBS})
# The OpenImageIO library the plugin is built against, by its soname (what the loader resolves):
# its resolved file's identity is part of the decoder's id in the compile cache's keys.
target_compile_definitions(kiln_compiler_plugin PRIVATE
    KILN_OIIO_LIBRARY="$<TARGET_FILE_DIR:OpenImageIO::OpenImageIO>/$<TARGET_SONAME_FILE_NAME:OpenImageIO::OpenImageIO>")
kiln_compiler_variant(kiln_compiler_lite image_decode_none.cpp EXCLUDE_FROM_ALL)

# libkiln_image_oiio.so: the OpenImageIO decoder as a module kiln-compile dlopen()s
# (compiler/image_plugin_abi.h). Hidden visibility: only the entry is exported, and the plugin's
# decode_image never binds to the executable's.
add_library(kiln_image_oiio MODULE image_plugin_oiio.cpp image_decode_oiio.cpp image_bytes.cpp)
set_target_properties(kiln_image_oiio PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
target_link_libraries(kiln_image_oiio PRIVATE kiln_format OpenImageIO::OpenImageIO)

# kiln-compile's operator new (large blocks on huge pages, huge_page_heap.cpp); not in sanitizer
# builds, whose runtime must keep its own to check every allocation.
set(KILN_COMPILE_HEAP huge_page_heap.cpp)
if(KILN_SANITIZE OR KILN_FUZZ)
    set(KILN_COMPILE_HEAP)
endif()
# kiln-compile does not link OpenImageIO (its ~260 libraries took 0.43 s to load on every run).
add_executable(kiln-compile main.cpp compile_summary.cpp ${KILN_COMPILE_HEAP})
target_link_libraries(kiln-compile PRIVATE kiln_compiler_plugin CLI11::CLI11 nlohmann_json::nlohmann_json)
add_dependencies(kiln-compile kiln_image_oiio)

# kiln-compile-lite: the same compiler without any image decoder (geometry-only scenes), whose
# closure is small enough to bundle for a bare GPU machine (scripts/bundle.sh). Built on request.
add_executable(kiln-compile-lite EXCLUDE_FROM_ALL main.cpp compile_summary.cpp ${KILN_COMPILE_HEAP})
target_link_libraries(kiln-compile-lite PRIVATE kiln_compiler_lite CLI11::CLI11 nlohmann_json::nlohmann_json)
