#pragma once
/// \file
/// The one place that spells the CUDA execution-space qualifiers. Everything that must run on both
/// the host and the device is marked `KILN_HD`; the macro is empty for plain C++ compilers.

#if defined(__CUDACC__)
#define KILN_HD __host__ __device__
#define KILN_DEVICE_CODE 1
#else
#define KILN_HD
#define KILN_DEVICE_CODE 0
#endif

#if defined(__CUDACC__)
#define KILN_INLINE __forceinline__
#else
#define KILN_INLINE inline __attribute__((always_inline))
#endif
