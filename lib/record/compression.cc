#include "record/compression.hpp"

#include <fmt/format.h>
#include <lz4frame.h>
#include <zstd.h>

#include "record/record_error.hpp"

namespace dofc::record {

void Compress(Compression c, const uint8_t* data, size_t size, std::vector<uint8_t>& out, int level,
              const std::string& name) {
  switch (c) {
    case Compression::kNone:
      out.assign(data, data + size);
      return;
    case Compression::kZstd: {
      out.resize(ZSTD_compressBound(size));
      const size_t n = ZSTD_compress(out.data(), out.size(), data, size, level);
      if (ZSTD_isError(n)) {
        throw RecordError(name, fmt::format("ZSTD_compress: {}", ZSTD_getErrorName(n)));
      }
      out.resize(n);
      return;
    }
    case Compression::kLz4: {
      LZ4F_preferences_t prefs{};
      prefs.frameInfo.contentSize = size;  // lets readers size their buffer
      out.resize(LZ4F_compressFrameBound(size, &prefs));
      const size_t n = LZ4F_compressFrame(out.data(), out.size(), data, size, &prefs);
      if (LZ4F_isError(n)) {
        throw RecordError(name, fmt::format("LZ4F_compressFrame: {}", LZ4F_getErrorName(n)));
      }
      out.resize(n);
      return;
    }
  }
}

void Decompress(Compression c, const uint8_t* data, size_t size, uint64_t uncompressed_size,
                std::vector<uint8_t>& out, const std::string& file, uint64_t offset) {
  // Sizes the data itself states are checked before allocating anything.
  if (c == Compression::kNone && size != uncompressed_size) {
    throw RecordError(file, offset,
                      fmt::format("uncompressed chunk holds {} bytes but says {}; the chunk is "
                                  "corrupt",
                                  size, uncompressed_size));
  }
  if (c == Compression::kZstd) {
    const unsigned long long declared = ZSTD_getFrameContentSize(data, size);
    if (declared != ZSTD_CONTENTSIZE_UNKNOWN && declared != uncompressed_size) {
      throw RecordError(file, offset,
                        declared == ZSTD_CONTENTSIZE_ERROR
                            ? std::string("zstd chunk: not a zstd frame; the chunk is corrupt")
                            : fmt::format("zstd chunk: the frame holds {} bytes but the chunk "
                                          "says {}; the chunk is corrupt",
                                          declared, uncompressed_size));
    }
  }
  out.resize(uncompressed_size);
  switch (c) {
    case Compression::kNone:
      std::copy(data, data + size, out.begin());
      return;
    case Compression::kZstd: {
      const size_t n = ZSTD_decompress(out.data(), out.size(), data, size);
      if (ZSTD_isError(n) || n != uncompressed_size) {
        throw RecordError(
            file, offset,
            fmt::format("zstd chunk does not decompress to its {} bytes ({}); the chunk is corrupt",
                        uncompressed_size,
                        ZSTD_isError(n) ? ZSTD_getErrorName(n) : fmt::format("got {}", n)));
      }
      return;
    }
    case Compression::kLz4: {
      LZ4F_dctx* ctx = nullptr;
      if (LZ4F_isError(LZ4F_createDecompressionContext(&ctx, LZ4F_VERSION))) {
        throw RecordError(file, offset, "LZ4F_createDecompressionContext failed");
      }
      size_t in_done = 0;
      size_t out_done = 0;
      size_t hint = 1;
      while (hint != 0 && in_done < size) {
        size_t in_n = size - in_done;
        size_t out_n = out.size() - out_done;
        hint = LZ4F_decompress(ctx, out.data() + out_done, &out_n, data + in_done, &in_n, nullptr);
        if (LZ4F_isError(hint)) {
          const std::string why = LZ4F_getErrorName(hint);
          LZ4F_freeDecompressionContext(ctx);
          throw RecordError(file, offset,
                            fmt::format("lz4 chunk is corrupt (LZ4F_decompress: {})", why));
        }
        in_done += in_n;
        out_done += out_n;
        if (in_n == 0 && out_n == 0) break;  // no progress: output full or input exhausted
      }
      LZ4F_freeDecompressionContext(ctx);
      if (out_done != uncompressed_size || hint != 0) {
        throw RecordError(file, offset,
                          fmt::format("lz4 chunk decompresses to {} bytes, not its {}; the chunk "
                                      "is corrupt or truncated",
                                      out_done, uncompressed_size));
      }
      return;
    }
  }
}

}  // namespace dofc::record
