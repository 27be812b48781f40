# Every public header of format/ and runtime/core/ compiles on its own: under g++ always, and under
# nvcc (as device-capable code) when the CUDA toolchain is present. Built as part of `all`, so a
# header that is not self-contained, or that uses host-only code in a KILN_HD function, breaks the build.
file(GLOB KILN_DEVICE_HEADERS RELATIVE ${PROJECT_SOURCE_DIR}
    ${PROJECT_SOURCE_DIR}/format/kiln_format.h
    ${PROJECT_SOURCE_DIR}/format/platform.h
    ${PROJECT_SOURCE_DIR}/runtime/core/*.h)
file(GLOB KILN_HOST_HEADERS RELATIVE ${PROJECT_SOURCE_DIR}
    ${PROJECT_SOURCE_DIR}/format/*.h)

set(host_sources)
foreach(header IN LISTS KILN_HOST_HEADERS KILN_DEVICE_HEADERS)
    string(MAKE_C_IDENTIFIER ${header} id)
    set(src ${CMAKE_CURRENT_BINARY_DIR}/host_${id}.cpp)
    file(CONFIGURE OUTPUT ${src} CONTENT "#include \"${header}\"\n#include \"${header}\"\n")
    list(APPEND host_sources ${src})
endforeach()
list(REMOVE_DUPLICATES host_sources)
add_library(kiln_header_check_host OBJECT ${host_sources})
target_link_libraries(kiln_header_check_host PRIVATE kiln_options)

if(KILN_HAVE_CUDA)
    set(device_sources)
    foreach(header IN LISTS KILN_DEVICE_HEADERS)
        string(MAKE_C_IDENTIFIER ${header} id)
        set(src ${CMAKE_CURRENT_BINARY_DIR}/device_${id}.cu)
        file(CONFIGURE OUTPUT ${src} CONTENT "#include \"${header}\"\n")
        list(APPEND device_sources ${src})
    endforeach()
    add_library(kiln_header_check_device OBJECT ${device_sources} device_integrator_check.cu)
    target_include_directories(kiln_header_check_device PRIVATE ${PROJECT_SOURCE_DIR})
endif()
