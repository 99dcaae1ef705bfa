// `dofc record`'s options into the run it joins, the topics it records and its file's options,
// with the messages a user sees for bad ones; no DDS.
#include "recorder/recorder_setup.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>

#include "model/input_error.hpp"
#include "record/mcap_types.hpp"

namespace dofc::recorder {
namespace {

namespace fs = std::filesystem;

std::string MessageOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const model::InputError& e) {
    return e.what();
  }
  return "(no error)";
}

fs::path TempDir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() /
                     ("dofc_recorder_setup_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

TEST(ResolveRun, FromRunJsonWithTheFlagsOverridingIt) {
  const fs::path dir = TempDir("join");
  std::ofstream(dir / "run.json") << R"({"domain": 17, "partition": "p1", "stations": [2, 9]})";
  RecorderOptions o;
  o.join_dir = dir.string();
  RecorderRun r = ResolveRun(o);
  EXPECT_EQ(r.domain, 17u);
  EXPECT_EQ(r.partition, "p1");
  EXPECT_EQ(r.pairs, 2);
  o.domain_id = 3;
  o.partition = "p2";
  o.expect_pairs = 0;
  r = ResolveRun(o);
  EXPECT_EQ(r.domain, 3u);
  EXPECT_EQ(r.partition, "p2");
  EXPECT_EQ(r.pairs, 0);
  fs::remove_all(dir);
}

TEST(ResolveRun, FromTheEnvironmentWithoutJoin) {
  setenv("DOFC_DOMAIN", "42", 1);
  setenv("DOFC_PARTITION", "env-part", 1);
  const RecorderRun r = ResolveRun(RecorderOptions{});
  unsetenv("DOFC_DOMAIN");
  unsetenv("DOFC_PARTITION");
  EXPECT_EQ(r.domain, 42u);
  EXPECT_EQ(r.partition, "env-part");
  EXPECT_EQ(r.pairs, -1);
}

TEST(ResolveRun, ADomainFromTheEnvironmentThatIsNotAnIdIsRefused) {
  for (const char* bad : {"abc", "", "7x", "-1", "233", "99999999999999999999"}) {
    SCOPED_TRACE(bad);
    setenv("DOFC_DOMAIN", bad, 1);
    const std::string m = MessageOf([] { ResolveRun(RecorderOptions{}); });
    EXPECT_EQ(m, std::string("$DOFC_DOMAIN = '") + bad +
                     "': expected a DDS domain id, an integer 0..232; set it to the run's "
                     "domain, unset it for domain 0, or pass --domain");
  }
  setenv("DOFC_DOMAIN", "232", 1);
  EXPECT_EQ(ResolveRun(RecorderOptions{}).domain, 232u);
  unsetenv("DOFC_DOMAIN");
  EXPECT_EQ(DomainFromEnvironment(), std::nullopt);
}

TEST(ResolveRun, AMissingOrForeignRunJsonIsRefusedWithItsPath) {
  const fs::path dir = TempDir("bad");
  RecorderOptions o;
  o.join_dir = dir.string();
  EXPECT_EQ(MessageOf([&] { ResolveRun(o); }),
            "dofc record --join " + dir.string() + ": no " + (dir / "run.json").string() +
                " (is this the --out directory of a `dofc testbed run`?)");
  std::ofstream(dir / "run.json") << R"({"partition": "p1"})";
  const std::string m = MessageOf([&] { ResolveRun(o); });
  EXPECT_EQ(m.rfind((dir / "run.json").string() + ": not a testbed run.json (", 0), 0u) << m;
  EXPECT_NE(m.find("it needs 'domain' and 'partition'"), std::string::npos) << m;
  fs::remove_all(dir);
}

TEST(SelectTopics, EveryTopicByDefaultOrTheNamedOnes) {
  RecorderOptions o;
  EXPECT_EQ(SelectTopics(o).size(), AllTopics().size());
  o.topics = {"dofc/status", "dofc/command"};
  const std::vector<const TopicCodec*> t = SelectTopics(o);
  ASSERT_EQ(t.size(), 2u);
  EXPECT_EQ(std::string(t[0]->topic()), "dofc/status");
  EXPECT_EQ(std::string(t[1]->topic()), "dofc/command");
  o.topics = {"dofc/command", "dofc/nope"};
  const std::string m = MessageOf([&] { SelectTopics(o); });
  EXPECT_EQ(m.rfind("dofc record --topics: unknown topic 'dofc/nope'; known: dofc/", 0), 0u) << m;
}

TEST(RecordingFileOptionsFrom, ThePathAndTheLimitsFromTheOptions) {
  RecorderOptions o;
  RecordingFileOptions f = RecordingFileOptionsFrom(o);
  EXPECT_EQ(f.path, "recording.mcap");
  EXPECT_EQ(f.encoding, "protobuf");
  EXPECT_EQ(f.mcap.compression, record::Compression::kZstd);
  EXPECT_EQ(f.mcap.chunk_size_bytes, 1024u * 1024u);
  EXPECT_EQ(f.mcap.chunk_duration_ns, 250'000'000u);
  EXPECT_EQ(f.buffer_bytes, size_t{512} << 20);
  o.join_dir = "/tmp/run";
  EXPECT_EQ(RecordingFileOptionsFrom(o).path, "/tmp/run/recording.mcap");
  o.out = "x.mcap";
  o.encoding = "cdr";
  o.compression = "none";
  o.split_size_mb = 2.0;
  o.split_duration_s = 5.0;
  o.snapshot_s = 3.0;
  f = RecordingFileOptionsFrom(o);
  EXPECT_EQ(f.path, "x.mcap");
  EXPECT_EQ(f.encoding, "cdr");
  EXPECT_EQ(f.mcap.compression, record::Compression::kNone);
  EXPECT_EQ(f.split_size_bytes, 2u * 1024u * 1024u);
  EXPECT_EQ(f.split_duration_s, 5.0);
  EXPECT_EQ(f.snapshot_s, 3.0);
}

TEST(RecordingFileOptionsFrom, RefusesABadEncodingCompressionOrChunkAge) {
  RecorderOptions o;
  o.encoding = "json";
  EXPECT_EQ(MessageOf([&] { RecordingFileOptionsFrom(o); }),
            "dofc record --encoding json: use protobuf or cdr");
  o = {};
  o.compression = "gzip";
  EXPECT_EQ(MessageOf([&] { RecordingFileOptionsFrom(o); }).rfind("dofc record --compression: ", 0),
            0u);
  for (double ms : {0.0, -1.0, 3.6e6 + 1.0}) {
    o = {};
    o.chunk_ms = ms;
    const std::string m = MessageOf([&] { RecordingFileOptionsFrom(o); });
    EXPECT_NE(m.find(": must be > 0 and at most 3600000 (one hour)"), std::string::npos) << m;
  }
  o = {};
  o.chunk_ms = 3.6e6;
  EXPECT_NO_THROW(RecordingFileOptionsFrom(o));
}

}  // namespace
}  // namespace dofc::recorder
