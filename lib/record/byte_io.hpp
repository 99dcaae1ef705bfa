#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace dofc::record {

/// Where a writer puts bytes: append-only, with a flush point. Implementations: FileSink (a
/// file, crash-safe up to the last Flush), MemorySink (tests).
class Sink {
 public:
  virtual ~Sink() = default;
  /// Appends `size` bytes. @throws RecordError on an I/O error.
  virtual void Write(const void* data, size_t size) = 0;
  /// Hands everything written so far to the OS (a process killed after Flush loses nothing of
  /// it). @throws RecordError.
  virtual void Flush() = 0;
  /// Bytes written so far (the offset of the next byte).
  virtual uint64_t Position() const = 0;
  /// A name for error messages (the path).
  virtual const std::string& name() const = 0;
};

/// Random-access bytes a reader parses. Implementations: FileSource (pread), MemorySource.
class Source {
 public:
  virtual ~Source() = default;
  /// Total size in bytes.
  virtual uint64_t Size() const = 0;
  /// Reads exactly `size` bytes at `offset` into `out` (resized).
  /// @throws RecordError if the range is past the end or the read fails.
  virtual void Read(uint64_t offset, size_t size, std::vector<uint8_t>& out) const = 0;
  virtual const std::string& name() const = 0;
};

/// A file opened for writing (created or truncated), buffered in user space: bytes reach the
/// OS at Flush(), when the buffer exceeds `buffer_bytes`, and at Close()/destruction.
class FileSink final : public Sink {
 public:
  /// @throws RecordError naming the path if the file cannot be created.
  explicit FileSink(std::string path, size_t buffer_bytes = 1 << 20);
  ~FileSink() override;  ///< Flushes and closes; errors are swallowed (call Close() to see them).
  FileSink(const FileSink&) = delete;
  FileSink& operator=(const FileSink&) = delete;

  void Write(const void* data, size_t size) override;
  void Flush() override;
  uint64_t Position() const override { return position_; }
  const std::string& name() const override { return path_; }
  /// Flushes, fsyncs if `sync`, closes. @throws RecordError.
  void Close(bool sync = false);

 private:
  std::string path_;
  int fd_ = -1;
  std::vector<uint8_t> buffer_;
  size_t buffer_bytes_;
  uint64_t position_ = 0;
};

/// An in-memory sink; `bytes()` is everything written.
class MemorySink final : public Sink {
 public:
  explicit MemorySink(std::string name = "memory") : name_(std::move(name)) {}
  void Write(const void* data, size_t size) override;
  void Flush() override { ++flushes_; }
  uint64_t Position() const override { return bytes_.size(); }
  const std::string& name() const override { return name_; }
  const std::vector<uint8_t>& bytes() const { return bytes_; }
  /// Flush() calls so far.
  int flushes() const { return flushes_; }

 private:
  std::string name_;
  std::vector<uint8_t> bytes_;
  int flushes_ = 0;
};

/// A file opened read-only; Read uses pread, so one FileSource may serve several readers.
class FileSource final : public Source {
 public:
  /// @throws RecordError naming the path if it cannot be opened (missing, a directory, no
  /// permission).
  explicit FileSource(std::string path);
  ~FileSource() override;
  FileSource(const FileSource&) = delete;
  FileSource& operator=(const FileSource&) = delete;

  uint64_t Size() const override { return size_; }
  void Read(uint64_t offset, size_t size, std::vector<uint8_t>& out) const override;
  const std::string& name() const override { return path_; }

 private:
  std::string path_;
  int fd_ = -1;
  uint64_t size_ = 0;
};

/// Bytes in memory (a copy), e.g. MemorySink::bytes() in a round-trip test.
class MemorySource final : public Source {
 public:
  explicit MemorySource(std::vector<uint8_t> bytes, std::string name = "memory")
      : bytes_(std::move(bytes)), name_(std::move(name)) {}
  uint64_t Size() const override { return bytes_.size(); }
  void Read(uint64_t offset, size_t size, std::vector<uint8_t>& out) const override;
  const std::string& name() const override { return name_; }

 private:
  std::vector<uint8_t> bytes_;
  std::string name_;
};

}  // namespace dofc::record
