// Compiles the whole integrator for the device, so a host-only construct in any KILN_HD function
// breaks the build (the CUDA backend reuses exactly these functions).
#include "runtime/core/integrator.h"

namespace kiln {

__global__ void device_integrator_check(SceneView scene, Camera camera, RenderSettings settings,
                                        PixelSample* out) {
    out[0] = render_pixel_sample(scene, camera, settings, blockIdx.x, threadIdx.x, 0);
}

} // namespace kiln
