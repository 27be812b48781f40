#pragma once
/// \file
/// Instancing in the compiler (issue 16): front ends place parsed meshes (MeshSourceIR) instead of
/// appending world triangles, and resolve_instancing decides what is stored once. A mesh placed
/// once stays flattened into world space; a mesh placed twice or more, by one source or by several
/// of identical content (same hash of the parsed object-space arrays), becomes one MeshIR (a Blas)
/// and one format::Instance per placement. docs/scene-format.md ("Instancing").

#include "compiler/mesh_builder.h"
#include "compiler/scene_ir.h"
#include "format/status.h"

#include <glm/glm.hpp>

#include <cstdint>
#include <string>

namespace kiln::compiler {

struct BlasBuildSettings;

/// Index of the parsed mesh with `key` in scene.mesh_sources, or kNone.
uint32_t find_mesh_source(const SceneIR& scene, const std::string& key);

/// Adds a parsed mesh to scene.mesh_sources; returns its index.
uint32_t add_mesh_source(SceneIR& scene, MeshSourceIR source);

/// What place_mesh_source did: triangles appended to the world (instancing off), or nothing yet
/// (`deferred`: resolve_instancing flattens or instances it and sets its object's counts).
/// `empty`: it keeps no triangle (appended none, or a first placement whose every triangle is
/// degenerate under its transform; false for a later deferred one).
struct PlaceResult {
    AppendResult appended;
    bool deferred = false;
    bool empty = false;
};

/// Places source `source` at `world_from_object` for object `object` (the index its ObjectIR has
/// or is about to get). With scene.instancing off the world triangles are appended at once;
/// with it on nothing is flattened yet (a mesh that ends up instanced never is), and
/// resolve_instancing puts the triangles of a first placement that is not instanced where
/// appending them now would have: the output is the same. `material` != kNone replaces the parts'
/// own materials (PlacementIR::material).
PlaceResult place_mesh_source(SceneIR& scene, uint32_t source, const glm::mat4& world_from_object, uint32_t object,
                              uint32_t material = format::kNone);

/// Whether the scene has world triangles or a first placement (still to be flattened) that
/// keeps one: what the world triangle arrays held on import before placement was deferred.
bool has_world_triangles(const SceneIR& scene);

/// After every front end ran: groups placements by content hash; a group of two or more becomes a
/// MeshIR in scene.meshes and Instances in scene.instances (its objects' counts set to the
/// mesh's). A placement whose triangle materials differ from the mesh's and are not one material
/// for all (which Instance::material would override) is flattened. Placements not instanced are
/// flattened: a source's first placement into its slot among the directly appended triangles,
/// later ones after all (PlacementIR). Frees the parsed meshes. Fails on a transform that is not
/// invertible in float or gives non-finite bounds. With `blas_settings` (what the compile builds
/// the Blas trees with) and scene.cache, each mesh's blas-sections entry is looked up first and
/// its key kept (MeshIR::sections_key) for the emit to store one.
Status resolve_instancing(SceneIR& scene, const BlasBuildSettings* blas_settings = nullptr);

/// Content hash (xxHash64) of a parsed mesh's arrays, materials excluded.
uint64_t mesh_source_hash(const MeshSourceIR& source);

/// The object-space triangle rows of `source` (append_mesh over its parts at the identity, each
/// part's material where its triangles name none) into `out`; returns the degenerate triangles
/// dropped. What a Blas holds before its tree orders it.
uint32_t object_space_triangles(const MeshSourceIR& source, TriangleArrays& out);

} // namespace kiln::compiler
