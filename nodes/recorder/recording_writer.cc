#include "recorder/recording_writer.hpp"

#include <fmt/format.h>

#include <chrono>
#include <filesystem>
#include <stdexcept>

#include "record/record_error.hpp"

namespace dofc::recorder {
namespace {

namespace fs = std::filesystem;

std::string Stem(const std::string& path) {
  const fs::path p(path);
  return (p.parent_path() / p.stem()).string();
}

}  // namespace

RecordingWriter::RecordingWriter(RecordingFileOptions options,
                                 std::vector<const TopicCodec*> topics)
    : options_(std::move(options)), topics_(std::move(topics)) {
  if (options_.encoding != "protobuf" && options_.encoding != "cdr") {
    throw std::invalid_argument(
        fmt::format("unknown encoding '{}'; use protobuf or cdr", options_.encoding));
  }
  const std::vector<uint8_t> fds = RecordingFileDescriptorSet();
  const std::string_view idl = WireIdlText();
  for (const TopicCodec* t : topics_) {
    record::Schema s;
    if (options_.encoding == "protobuf") {
      s.name = t->proto_descriptor()->full_name();
      s.encoding = "protobuf";
      s.data = fds;
    } else {
      s.name = t->idl_type_name();
      s.encoding = "omgidl";
      s.data.assign(idl.begin(), idl.end());
    }
    schemas_.push_back(std::move(s));
  }
  dropped_.assign(topics_.size(), 0);
  written_.assign(topics_.size(), 0);
  if (options_.snapshot_s <= 0.0) {
    OpenFile(options_.split_size_bytes > 0 || options_.split_duration_s > 0.0 ? NextSplitPath()
                                                                              : options_.path);
  }
  thread_ = std::thread([this] { Run(); });
}

RecordingWriter::~RecordingWriter() {
  try {
    Finish(record::Metadata{"dofc.recording", {{"note", "closed without a summary"}}});
  } catch (...) {
  }
}

std::string RecordingWriter::NextSplitPath() {
  return fmt::format("{}_{:03d}.mcap", Stem(options_.path), split_index_++);
}

void RecordingWriter::OpenFile(const std::string& path) {
  sink_ = std::make_unique<record::FileSink>(path);
  writer_ = std::make_unique<record::McapWriter>(*sink_, options_.mcap);
  for (size_t i = 0; i < topics_.size(); ++i) {
    const record::Schema& s = schemas_[i];
    const uint16_t sid = writer_->AddSchema(s.name, s.encoding, s.data);
    writer_->AddChannel(topics_[i]->topic(), options_.encoding == "protobuf" ? "protobuf" : "cdr",
                        sid, {{"dds_type", topics_[i]->idl_type_name()}});
  }
  writer_->FlushChunk();  // header, schemas and channels reach the disk at once
  file_start_ns_ = 0;
  std::lock_guard<std::mutex> lock(mu_);
  files_.push_back(path);
}

void RecordingWriter::CloseFile(const record::Metadata* metadata) {
  if (!writer_) return;
  if (metadata != nullptr) writer_->AddMetadata(*metadata);
  writer_->Close();
  sink_->Close();
  writer_.reset();
  sink_.reset();
  chunk_since_.reset();
}

void RecordingWriter::WriteOne(const QueuedMessage& m) {
  if (options_.snapshot_s > 0.0) {
    ring_.push_back(m);
    const auto keep_ns = static_cast<uint64_t>(options_.snapshot_s * 1e9);
    while (!ring_.empty() && ring_.back().log_time_ns - ring_.front().log_time_ns > keep_ns) {
      ring_.pop_front();
    }
    return;
  }
  if (file_start_ns_ == 0) file_start_ns_ = m.log_time_ns;
  const bool by_size =
      options_.split_size_bytes > 0 && writer_->bytes_written() >= options_.split_size_bytes;
  const bool by_time =
      options_.split_duration_s > 0.0 &&
      static_cast<double>(m.log_time_ns - file_start_ns_) >= options_.split_duration_s * 1e9;
  if (by_size || by_time) {
    const record::Metadata md{"dofc.recording", {{"split", by_size ? "size" : "duration"}}};
    CloseFile(&md);
    OpenFile(NextSplitPath());
    file_start_ns_ = m.log_time_ns;
  }
  writer_->Write(m.topic, m.sequence, m.log_time_ns, m.publish_time_ns,
                 reinterpret_cast<const uint8_t*>(m.payload.data()), m.payload.size());
  if (!writer_->chunk_open()) {
    chunk_since_.reset();  // closed by size or log-time span
  } else if (!chunk_since_) {
    chunk_since_ = std::chrono::steady_clock::now();
  }
}

std::chrono::steady_clock::duration RecordingWriter::ChunkAge() const {
  return std::chrono::nanoseconds(options_.mcap.chunk_duration_ns);
}

void RecordingWriter::CloseOldChunk() {
  if (!chunk_since_ || options_.mcap.chunk_duration_ns == 0 || !writer_ || !error_.empty()) {
    return;
  }
  if (std::chrono::steady_clock::now() - *chunk_since_ < ChunkAge()) return;
  try {
    writer_->FlushChunk();  // compressed, written and handed to the OS (write(2)) now
  } catch (const std::exception& e) {
    std::lock_guard<std::mutex> lock(mu_);
    error_ = e.what();
  }
  chunk_since_.reset();
}

void RecordingWriter::Run() {
  std::deque<QueuedMessage> local;
  std::vector<uint64_t> wrote(topics_.size(), 0);
  while (true) {
    bool snapshot = false;
    bool stop = false;
    {
      std::unique_lock<std::mutex> lock(mu_);
      const auto ready = [&] { return !queue_.empty() || stop_ || snapshot_requested_; };
      if (chunk_since_ && options_.mcap.chunk_duration_ns > 0) {
        cv_.wait_until(lock, *chunk_since_ + ChunkAge(), ready);
      } else {
        cv_.wait(lock, ready);
      }
      local.swap(queue_);
      queued_bytes_ = 0;
      room_.notify_all();
      snapshot = snapshot_requested_;
      snapshot_requested_ = false;
      stop = stop_;
    }
    std::fill(wrote.begin(), wrote.end(), 0);
    for (const QueuedMessage& m : local) {
      if (!error_.empty()) break;
      try {
        WriteOne(m);
        ++wrote[m.topic];
      } catch (const std::exception& e) {
        std::lock_guard<std::mutex> lock(mu_);
        error_ = e.what();
      }
    }
    local.clear();
    CloseOldChunk();
    if (snapshot && error_.empty()) {
      try {
        OpenFile(fmt::format("{}-snapshot-{}.mcap", Stem(options_.path), snapshot_index_++));
        for (const QueuedMessage& m : ring_) {
          writer_->Write(m.topic, m.sequence, m.log_time_ns, m.publish_time_ns,
                         reinterpret_cast<const uint8_t*>(m.payload.data()), m.payload.size());
          ++wrote[m.topic];
        }
        const record::Metadata md{"dofc.recording",
                                  {{"snapshot_s", fmt::format("{}", options_.snapshot_s)},
                                   {"messages", std::to_string(ring_.size())}}};
        CloseFile(&md);
        ring_.clear();
      } catch (const std::exception& e) {
        std::lock_guard<std::mutex> lock(mu_);
        error_ = e.what();
      }
    }
    {
      std::lock_guard<std::mutex> lock(mu_);
      for (size_t i = 0; i < wrote.size(); ++i) {
        if (options_.snapshot_s <= 0.0 || snapshot) written_[i] += wrote[i];
      }
      if (stop && queue_.empty()) break;
    }
  }
}

void RecordingWriter::Push(std::vector<QueuedMessage>& batch) {
  {
    std::unique_lock<std::mutex> lock(mu_);
    const auto until = std::chrono::steady_clock::now() +
                       std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                           std::chrono::duration<double>(options_.block_s));
    for (QueuedMessage& m : batch) {
      const size_t bytes = m.payload.size() + sizeof(QueuedMessage);
      if (queued_bytes_ + bytes > options_.buffer_bytes && !stop_ && error_.empty()) {
        cv_.notify_one();
        room_.wait_until(lock, until, [&] {
          return queued_bytes_ + bytes <= options_.buffer_bytes || stop_ || !error_.empty();
        });
      }
      if (queued_bytes_ + bytes > options_.buffer_bytes || stop_) {
        ++dropped_[m.topic];
        continue;
      }
      queued_bytes_ += bytes;
      queue_.push_back(std::move(m));
    }
  }
  batch.clear();
  cv_.notify_one();
}

void RecordingWriter::TriggerSnapshot() {
  // Outside snapshot mode the snapshot path would replace the open recording by a snapshot
  // file and close it, leaving no writer for the next message (and the recording empty).
  if (options_.snapshot_s <= 0.0) return;
  {
    std::lock_guard<std::mutex> lock(mu_);
    snapshot_requested_ = true;
  }
  cv_.notify_one();
}

void RecordingWriter::Finish(const record::Metadata& metadata) {
  if (finished_) return;
  finished_ = true;
  {
    std::lock_guard<std::mutex> lock(mu_);
    stop_ = true;
  }
  cv_.notify_one();
  if (thread_.joinable()) thread_.join();
  CloseFile(&metadata);
  if (!error_.empty()) throw record::RecordError(options_.path, error_);
}

std::vector<uint64_t> RecordingWriter::dropped() const {
  std::lock_guard<std::mutex> lock(mu_);
  return dropped_;
}
std::vector<uint64_t> RecordingWriter::written() const {
  std::lock_guard<std::mutex> lock(mu_);
  return written_;
}
std::vector<std::string> RecordingWriter::files() const {
  std::lock_guard<std::mutex> lock(mu_);
  return files_;
}
std::string RecordingWriter::error() const {
  std::lock_guard<std::mutex> lock(mu_);
  return error_;
}

}  // namespace dofc::recorder
