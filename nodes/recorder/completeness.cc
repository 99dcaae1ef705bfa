#include "recorder/completeness.hpp"

#include <algorithm>
#include <fstream>

#include "recorder/injected_counts.hpp"

namespace dofc::recorder {

namespace fs = std::filesystem;
using nlohmann::json;

uint64_t TopicCompleteness::LostInDds() const { return dds_sample_lost + dds_sample_rejected; }

void Completeness::Observe(size_t topic, dds_instance_handle_t writer, const SampleFacts& f) {
  TopicCompleteness& t = topics_.at(topic);
  ++t.received;
  if (writers_.try_emplace(std::make_pair(topic, writer), true).second) ++t.writers;
  if (!f.has_step) return;
  const auto key = std::make_tuple(topic, writer, f.key);
  const auto [it, fresh] = steps_.try_emplace(key, StepRange{f.step, f.step});
  if (fresh) return;
  StepRange& r = it->second;
  if (f.step > r.last + 1) {
    t.step_gaps += static_cast<uint64_t>(f.step - r.last - 1);
  } else if (f.step <= r.last) {
    ++t.out_of_order;
  }
  r.first = std::min(r.first, f.step);
  r.last = std::max(r.last, f.step);
}

uint64_t Completeness::EndGaps(size_t topic) const {
  // Each writer's step range over all its keys, then what each key lacks of it at either end.
  std::map<dds_instance_handle_t, StepRange> writer_range;
  for (const auto& [key, r] : steps_) {
    if (std::get<0>(key) != topic) continue;
    const auto [it, fresh] = writer_range.emplace(std::get<1>(key), r);
    if (!fresh) {
      it->second.first = std::min(it->second.first, r.first);
      it->second.last = std::max(it->second.last, r.last);
    }
  }
  uint64_t gaps = 0;
  for (const auto& [key, r] : steps_) {
    if (std::get<0>(key) != topic) continue;
    const StepRange& w = writer_range.at(std::get<1>(key));
    gaps += static_cast<uint64_t>(r.first - w.first) + static_cast<uint64_t>(w.last - r.last);
  }
  return gaps;
}

std::string Completeness::ReadInjected(const fs::path& dir,
                                       const std::vector<const TopicCodec*>& topics) {
  const InjectedCounts counts = ReadInjectedCounts(dir);
  for (size_t i = 0; i < topics.size(); ++i) {
    const auto it = counts.by_topic.find(topics[i]->topic());
    topics_[i].injected = it == counts.by_topic.end() ? 0 : it->second;
  }
  return counts.source;
}

json Completeness::ToJson(const std::vector<const TopicCodec*>& topics,
                          const std::vector<uint64_t>& written) const {
  json out = json::object();
  for (size_t i = 0; i < topics.size(); ++i) {
    const TopicCompleteness& t = topics_[i];
    out[topics[i]->topic()] = {{"received", t.received},
                               {"written", i < written.size() ? written[i] : 0},
                               {"writers", t.writers},
                               {"matched_writers", t.matched_writers},
                               {"invalid", t.invalid},
                               {"step_gaps", t.step_gaps + EndGaps(i)},
                               {"out_of_order", t.out_of_order},
                               {"dds_sample_lost", t.dds_sample_lost},
                               {"dds_sample_rejected", t.dds_sample_rejected},
                               {"lost_in_dds", t.LostInDds()},
                               {"dropped_by_recorder", t.recorder_dropped},
                               {"injected", t.injected}};
  }
  return out;
}

}  // namespace dofc::recorder
