#include "record/byte_io.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "record/record_error.hpp"

namespace dofc::record {

FileSink::FileSink(std::string path, size_t buffer_bytes)
    : path_(std::move(path)), buffer_bytes_(buffer_bytes) {
  fd_ = ::open(path_.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd_ < 0) {
    throw RecordError(path_, fmt::format("cannot create the file: {}; check that the directory "
                                         "exists and is writable",
                                         std::strerror(errno)));
  }
  buffer_.reserve(buffer_bytes_);
}

FileSink::~FileSink() {
  try {
    Close();
  } catch (...) {
  }
}

void FileSink::Write(const void* data, size_t size) {
  if (fd_ < 0) throw RecordError(path_, "write after close");
  const auto* p = static_cast<const uint8_t*>(data);
  if (buffer_.size() + size > buffer_bytes_) {
    Flush();
    if (size >= buffer_bytes_) {  // large writes bypass the buffer
      buffer_.assign(p, p + size);
      Flush();
      position_ += size;
      return;
    }
  }
  buffer_.insert(buffer_.end(), p, p + size);
  position_ += size;
}

void FileSink::Flush() {
  size_t done = 0;
  while (done < buffer_.size()) {
    const ssize_t n = ::write(fd_, buffer_.data() + done, buffer_.size() - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      throw RecordError(path_, position_ - (buffer_.size() - done),
                        fmt::format("write failed: {}; is the disk full?", std::strerror(errno)));
    }
    done += static_cast<size_t>(n);
  }
  buffer_.clear();
}

void FileSink::Close(bool sync) {
  if (fd_ < 0) return;
  Flush();
  if (sync && ::fsync(fd_) != 0) {
    const int e = errno;
    ::close(fd_);
    fd_ = -1;
    throw RecordError(path_, fmt::format("fsync failed: {}", std::strerror(e)));
  }
  if (::close(fd_) != 0) {
    fd_ = -1;
    throw RecordError(path_, fmt::format("close failed: {}", std::strerror(errno)));
  }
  fd_ = -1;
}

void MemorySink::Write(const void* data, size_t size) {
  const auto* p = static_cast<const uint8_t*>(data);
  bytes_.insert(bytes_.end(), p, p + size);
}

FileSource::FileSource(std::string path) : path_(std::move(path)) {
  fd_ = ::open(path_.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd_ < 0) {
    throw RecordError(path_, fmt::format("cannot open the recording: {}", std::strerror(errno)));
  }
  struct stat st {};
  if (::fstat(fd_, &st) != 0 || !S_ISREG(st.st_mode)) {
    ::close(fd_);
    fd_ = -1;
    throw RecordError(path_, "not a regular file; give the path of an .mcap file");
  }
  size_ = static_cast<uint64_t>(st.st_size);
}

FileSource::~FileSource() {
  if (fd_ >= 0) ::close(fd_);
}

void FileSource::Read(uint64_t offset, size_t size, std::vector<uint8_t>& out) const {
  if (offset > size_ || size > size_ - offset) {
    throw RecordError(path_, offset,
                      fmt::format("{} bytes requested but the file ends at {}", size, size_));
  }
  out.resize(size);
  size_t done = 0;
  while (done < size) {
    const ssize_t n =
        ::pread(fd_, out.data() + done, size - done, static_cast<off_t>(offset + done));
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      throw RecordError(path_, offset + done,
                        fmt::format("read failed: {}", n < 0 ? std::strerror(errno) : "EOF"));
    }
    done += static_cast<size_t>(n);
  }
}

void MemorySource::Read(uint64_t offset, size_t size, std::vector<uint8_t>& out) const {
  if (offset > bytes_.size() || size > bytes_.size() - offset) {
    throw RecordError(
        name_, offset,
        fmt::format("{} bytes requested but the data ends at {}", size, bytes_.size()));
  }
  out.assign(bytes_.begin() + static_cast<std::ptrdiff_t>(offset),
             bytes_.begin() + static_cast<std::ptrdiff_t>(offset + size));
}

}  // namespace dofc::record
