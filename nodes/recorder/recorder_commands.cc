#include "recorder/recorder_commands.hpp"

#include <fmt/format.h>

#include <filesystem>
#include <iostream>
#include <memory>

#include "model/input_error.hpp"
#include "record/mcap_recover.hpp"
#include "record/record_error.hpp"
#include "recorder/bag_export.hpp"
#include "recorder/bag_info.hpp"
#include "recorder/bag_play.hpp"
#include "recorder/recorder_node.hpp"
#include "transport/topic_names.hpp"

namespace dofc::recorder {
namespace {

// Runs `f`, turning a damaged or missing recording into bad input (exit 2).
int AsInput(const std::function<int()>& f) {
  try {
    return f();
  } catch (const record::RecordError& e) {
    throw model::InputError(e.what());
  }
}

int RunRecover(const std::string& in, std::string out) {
  if (out.empty()) {
    const std::filesystem::path p(in);
    out = (p.parent_path() / (p.stem().string() + "-recovered.mcap")).string();
  }
  std::error_code ec;
  if (std::filesystem::exists(out) && std::filesystem::equivalent(in, out, ec)) {
    throw model::InputError(
        fmt::format("dofc bag recover: --out {} is the input; write the "
                    "recovered file elsewhere",
                    out));
  }
  const record::FileSource src(in);
  // Written beside the output and renamed at the end: a failed recover leaves no output file.
  const std::string partial = out + ".partial";
  record::RecoverResult r;
  try {
    record::FileSink sink(partial);
    r = record::RecoverMcap(src, sink);
    sink.Close(/*sync=*/true);
    std::filesystem::rename(partial, out);
  } catch (...) {
    std::filesystem::remove(partial, ec);
    throw;
  }
  std::cout << fmt::format(
      "dofc bag recover: {} -> {}: {} messages kept, {} chunks kept, {} chunks dropped, {} "
      "damaged records skipped, {} bytes skipped ({} resyncs)",
      in, out, r.messages, r.chunks_kept, r.chunks_dropped, r.records_skipped, r.bytes_skipped,
      r.resyncs);
  if (r.unknown_channel_messages > 0) {
    std::cout << fmt::format(", {} messages left out (their channel record is lost)",
                             r.unknown_channel_messages);
  }
  if (r.input_truncated) {
    std::cout << fmt::format("; the input was truncated ({}; {} bytes usable)", r.truncation,
                             r.input_valid_bytes);
  }
  std::cout << '\n';
  for (const auto& b : r.skipped) {
    std::cout << fmt::format("  skipped {} bytes at offset {} ({}): {}\n", b.length, b.offset,
                             b.kind, b.reason);
  }
  return 0;
}

}  // namespace

void AddRecorderCommands(CLI::App& app, std::function<int()>& run) {
  auto ro = std::make_shared<RecorderOptions>();
  CLI::App* rec = app.add_subcommand(
      "record", "Record dofc DDS topics to an MCAP file (until the plant is done or Ctrl-C)");
  rec->add_option("--join", ro->join_dir, "Testbed --out directory to attach to (its run.json)");
  rec->add_option("--domain", ro->domain_id, "DDS domain id (default: run.json, $DOFC_DOMAIN, 0)");
  rec->add_option("--partition", ro->partition,
                  "DDS partition (default: run.json, $DOFC_PARTITION)");
  rec->add_flag("--all-interfaces", ro->all_interfaces, "Not loopback-only");
  rec->add_option("--interface", ro->interface_address,
                  "Bind DDS to this IPv4 address only, multicast off (multi-host runs)");
  rec->add_option("--peers", ro->peers, "Unicast discovery peers, with --interface")
      ->delimiter(',');
  rec->add_option("--secure", ro->secure_dir, "DDS Security material (identity 'recorder')");
  rec->add_option("--topics", ro->topics, "Topics to record (default: every dofc/* topic)")
      ->delimiter(',');
  rec->add_option("--out", ro->out, "MCAP file (default: DIR/recording.mcap or ./recording.mcap)");
  rec->add_option("--encoding", ro->encoding, "protobuf (default) or cdr (the DDS bytes)")
      ->check(CLI::IsMember({"protobuf", "cdr"}));
  rec->add_option("--compression", ro->compression, "zstd (default), lz4 or none")
      ->check(CLI::IsMember({"zstd", "lz4", "none"}));
  rec->add_option("--chunk-kb", ro->chunk_kb, "Chunk size [KiB] (default 1024)");
  rec->add_option("--chunk-ms", ro->chunk_ms,
                  "Close a chunk after this long [ms] (default 250): what a crash can lose");
  rec->add_option("--split-size", ro->split_size_mb, "New file every MB (0: one file)");
  rec->add_option("--split-duration", ro->split_duration_s, "New file every S seconds");
  rec->add_option("--snapshot", ro->snapshot_s,
                  fmt::format("Keep only the last S seconds in memory; write them on SIGUSR1 "
                              "or a {} FAILED/'snapshot' sample",
                              transport::kStatusTopic));
  rec->add_option("--buffer-mb", ro->buffer_mb, "Queue bound before the recorder drops [MiB]");
  rec->add_option("--expect-pairs", ro->expect_pairs,
                  "Pairs whose writers to wait for before READY (default: run.json stations)");
  rec->add_option("--ready-timeout", ro->ready_timeout_s, "Wait for the writers at most [s]");
  rec->add_option("--max-duration", ro->max_duration_s, "Stop after S seconds (0: never)");
  rec->callback([&run, ro] { run = [ro] { return AsInput([ro] { return RunRecorder(*ro); }); }; });

  CLI::App* bag = app.add_subcommand("bag", "Inspect, replay, export and repair recordings");
  bag->require_subcommand(1);
  auto file = std::make_shared<std::string>();
  auto as_json = std::make_shared<bool>(false);
  CLI::App* info = bag->add_subcommand("info", "Channels, counts, time range and losses");
  info->add_option("file", *file, "MCAP file")->required();
  info->add_flag("--json", *as_json, "JSON output");
  info->callback([&run, file, as_json] {
    run = [file, as_json] { return AsInput([&] { return RunBagInfo(*file, *as_json); }); };
  });

  auto ex = std::make_shared<std::tuple<std::string, std::string, bool, bool, std::string>>();
  CLI::App* exp = bag->add_subcommand("export", "One row per sample of a topic (CSV or JSON)");
  exp->add_option("file", std::get<0>(*ex), "MCAP file")->required();
  exp->add_option("--topic", std::get<1>(*ex), "Topic, e.g. dofc/plant_state")->required();
  exp->add_flag("--csv", std::get<2>(*ex), "CSV (default)");
  exp->add_flag("--json", std::get<3>(*ex), "JSON array of objects");
  exp->add_option("--out", std::get<4>(*ex), "Output file (default: stdout)");
  exp->callback([&run, ex] {
    run = [ex] {
      return AsInput([&] {
        return RunBagExport(std::get<0>(*ex), std::get<1>(*ex), std::get<3>(*ex), std::get<4>(*ex));
      });
    };
  });

  auto po = std::make_shared<PlayOptions>();
  CLI::App* play = bag->add_subcommand("play", "Republish a recording with its original timing");
  play->add_option("file", po->file, "MCAP file")->required();
  play->add_option("--rate", po->rate, "Speed factor (default 1)");
  play->add_option("--topics", po->topics, "Topics to play (default: all)")->delimiter(',');
  play->add_option("--start", po->start_s, "From S seconds after the first message");
  play->add_option("--end", po->end_s, "Up to S seconds after the first message");
  play->add_option("--domain", po->domain_id, "DDS domain id (default $DOFC_DOMAIN, 0)");
  play->add_option("--partition", po->partition, "DDS partition");
  play->add_flag("--all-interfaces", po->all_interfaces, "Not loopback-only");
  play->add_option("--wait-readers", po->wait_readers_s,
                   "Wait up to S s for readers on every played topic first (default 5)");
  play->add_option("--readers", po->min_readers, "Readers to wait for per topic (default 1)");
  play->add_flag("--lockstep", po->lockstep,
                 "Ignore timing: send step k+1's sensor samples only after every matched "
                 "command writer answered step k (deterministic replay into sa nodes)");
  play->add_option("--gate-timeout", po->gate_timeout_s, "Lockstep: wait this long at most [s]");
  play->callback([&run, po] { run = [po] { return AsInput([po] { return RunBagPlay(*po); }); }; });

  auto rv = std::make_shared<std::pair<std::string, std::string>>();
  CLI::App* rec2 = bag->add_subcommand(
      "recover", "Salvage a truncated or damaged recording into a complete one (intact records)");
  rec2->add_option("file", rv->first, "MCAP file")->required();
  rec2->add_option("--out", rv->second, "Output (default: <stem>-recovered.mcap)");
  rec2->callback([&run, rv] {
    run = [rv] { return AsInput([rv] { return RunRecover(rv->first, rv->second); }); };
  });
}

}  // namespace dofc::recorder
