# Host-side loading shared by the backends: a SceneView over a validated, mapped .kiln file, and
# the AOV definitions every backend fills.
add_library(kiln_runtime_host STATIC
    scene_loader.cpp
    file_kind.cpp
)
target_link_libraries(kiln_runtime_host PUBLIC kiln_runtime_core kiln_format_io)
