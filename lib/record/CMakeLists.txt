# MCAP recording files: writer, reader (summary or linear scan of a crashed file), recovery.
# Knows nothing of DDS, dofc's wire types or design/: the recorder node (nodes/recorder) turns
# DDS samples into messages. Depends on libzstd, liblz4 and zlib (Debian: libzstd-dev,
# liblz4-dev, zlib1g-dev).
find_path(ZSTD_INCLUDE_DIR zstd.h REQUIRED)
find_library(ZSTD_LIBRARY zstd REQUIRED)
find_path(LZ4_INCLUDE_DIR lz4frame.h REQUIRED)
find_library(LZ4_LIBRARY lz4 REQUIRED)
find_package(ZLIB REQUIRED)  # crc32 (zlib1g-dev)

add_library(dofc_record
  byte_io.cc
  compression.cc
  crc32.cc
  mcap_codec.cc
  mcap_reader.cc
  mcap_recover.cc
  mcap_writer.cc
  record_error.cc
  record_scanner.cc)
add_library(dofc::record ALIAS dofc_record)
target_include_directories(dofc_record PUBLIC ${PROJECT_SOURCE_DIR}/lib)
target_include_directories(dofc_record PRIVATE ${ZSTD_INCLUDE_DIR} ${LZ4_INCLUDE_DIR})
target_link_libraries(dofc_record PRIVATE fmt::fmt ZLIB::ZLIB ${ZSTD_LIBRARY} ${LZ4_LIBRARY})
dofc_target_defaults(dofc_record)
