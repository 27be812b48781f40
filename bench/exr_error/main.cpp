// kiln-exr-error REFERENCE IMAGE...: for each IMAGE, the mean and the root mean square over pixels
// and colour channels of |I - R| / (R + 0.01) against REFERENCE, the error bench/adaptive_bench.py
// computes with oiiotool, printed as "IMAGE MEAN RMS". R, G and B are read (tinyexr's LoadEXR); the
// images must have the reference's size. Exit 1 with the file's name on any failure.

#include <tinyexr.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

namespace {

struct Rgba {
    std::vector<float> pixels; ///< 4 floats per pixel
    int width = 0, height = 0;
};

bool load(const char* path, Rgba& out) {
    float* data = nullptr;
    const char* err = nullptr;
    if (LoadEXR(&data, &out.width, &out.height, path, &err) != TINYEXR_SUCCESS) {
        std::fprintf(stderr, "kiln-exr-error: %s: %s\n", path, err != nullptr ? err : "cannot read");
        if (err != nullptr) FreeEXRErrorMessage(err);
        return false;
    }
    out.pixels.assign(data, data + size_t(out.width) * size_t(out.height) * 4);
    std::free(data);
    return true;
}

} // namespace

int main(int argc, char** argv) {
    if (argc < 3) {
        std::fprintf(stderr, "usage: kiln-exr-error REFERENCE.exr IMAGE.exr...\n");
        return 2;
    }
    Rgba ref;
    if (!load(argv[1], ref)) return 1;
    for (int i = 2; i < argc; ++i) {
        Rgba img;
        if (!load(argv[i], img)) return 1;
        if (img.width != ref.width || img.height != ref.height) {
            std::fprintf(stderr, "kiln-exr-error: %s: %dx%d, the reference is %dx%d\n", argv[i], img.width, img.height,
                         ref.width, ref.height);
            return 1;
        }
        double sum = 0.0, sum2 = 0.0;
        const size_t pixels = size_t(ref.width) * size_t(ref.height);
        for (size_t p = 0; p < pixels; ++p) {
            for (size_t c = 0; c < 3; ++c) {
                const double r = ref.pixels[4 * p + c];
                const double e = std::fabs(double(img.pixels[4 * p + c]) - r) / (r + 0.01);
                sum += e;
                sum2 += e * e;
            }
        }
        const double n = double(pixels) * 3.0;
        std::printf("%s %.9g %.9g\n", argv[i], sum / n, std::sqrt(sum2 / n));
    }
    return 0;
}
