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

/// KILN_CUDA_TRY for the calls that can first see a kernel's fault: the launch check right after
/// `kernel<<<...>>>` and the synchronisation that waits for it. An asynchronous error (illegal
/// address, launch failure, trap) surfaces at the next synchronising call, so that call names the
/// kernel (or stage) whose work it waited for; the message then reads "CUDA error in kernel NAME".
#define KILN_CUDA_KERNEL_TRY(expr, kernel_name)                                                    \
    do {                                                                                           \
        const cudaError_t kiln_cuda_err_ = (expr);                                                 \
        if (kiln_cuda_err_ != cudaSuccess) {                                                       \
            return ::kiln::Status::error(std::string("CUDA error in kernel ") + (kernel_name) +   \
                                         ": " + cudaGetErrorString(kiln_cuda_err_) + " in `" #expr \
                                         "` (" __FILE__ ":" + std::to_string(__LINE__) + ")");     \
        }                                                                                          \
    } while (0)
