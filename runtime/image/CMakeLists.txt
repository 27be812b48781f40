# A small compiled-in image writer (EXR via tinyexr + zlib, PNG via stb_image_write): the runtime
# must not link OpenImageIO.
find_library(ZLIB_STATIC_LIB NAMES libz.a)
if(NOT ZLIB_STATIC_LIB)
    find_package(ZLIB REQUIRED)
    set(ZLIB_STATIC_LIB ZLIB::ZLIB)
endif()
add_library(kiln_image STATIC
    image_codecs.cpp
    image_writer.cpp
)
target_link_libraries(kiln_image PUBLIC kiln_options PRIVATE kiln_format_io ${ZLIB_STATIC_LIB})
