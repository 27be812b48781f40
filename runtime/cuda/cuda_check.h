#pragma once
/// \file
/// Checked CUDA calls: every runtime call's error becomes a Status naming the expression, file and
/// line (cuda-samples' helper_cuda.h habit), returned from the enclosing function.

#include "format/status.h"

#include <cuda_runtime.h>

#include <string>

#define KILN_CUDA_TRY(expr)                                                                        \
    do {                                                                                           \
        const cudaError_t kiln_cuda_err_ = (expr);                                                 \
        if (kiln_cuda_err_ != cudaSuccess) {                                                       \
            return ::kiln::Status::error(std::string("CUDA error: ") +                             \
                                         cudaGetErrorString(kiln_cuda_err_) + " in `" #expr "` (" \
                                         __FILE__ ":" + std::to_string(__LINE__) + ")");           \
        }                                                                                          \
    } while (0)
