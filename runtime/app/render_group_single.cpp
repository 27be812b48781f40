// kiln-render's RenderGroup: this process alone, with --gpus driving several devices of it.
#include "runtime/app/multi_device.h"
#include "runtime/app/render_group.h"

namespace kiln::app {

namespace {
RenderGroup* g_group = nullptr;
}

RenderGroup* current_render_group() { return g_group; }

RenderGroup::RenderGroup(int&, char**&) { g_group = this; }
RenderGroup::~RenderGroup() { g_group = nullptr; }

Status RenderGroup::make_backend(const SceneView& scene, const RenderSettings& settings,
                                 const BackendOptions& options, const std::string& gpus,
                                 std::unique_ptr<RenderBackend>& out) {
    if (gpus.empty()) return app::make_backend(scene, settings, options, out);
    return make_multi_device_backend(scene, settings, options, gpus, out);
}

int RenderGroup::serve(RenderBackend&) { return 0; }
std::string RenderGroup::message_prefix() const { return {}; }
void RenderGroup::abort_if_distributed(int) const {}

} // namespace kiln::app
