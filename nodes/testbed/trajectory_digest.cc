#include "testbed/trajectory_digest.hpp"

#include <algorithm>
#include <cstddef>

#include "testbed/trajectory_reader.hpp"

namespace dofc::nodes {
namespace {

// EnergyProfile one row at a time, for a known row count.
class ProfileBuilder {
 public:
  explicit ProfileBuilder(int64_t rows) : tenth_(std::max<int64_t>(1, rows / 10)) {
    p_.rows = rows;
  }
  void Add(int64_t k, double e) {
    if (k == 0) p_.initial_j = e;
    p_.final_j = e;
    if (k < tenth_) p_.first_tenth_peak_j = k == 0 ? e : std::max(p_.first_tenth_peak_j, e);
    if (k >= p_.rows - tenth_) {
      p_.last_tenth_peak_j = k == p_.rows - tenth_ ? e : std::max(p_.last_tenth_peak_j, e);
    }
    // Rows of the first tenth cannot pass 1.01 x its peak; the peak is known past it.
    if (k >= tenth_ && p_.first_above_row < 0 && e > 1.01 * p_.first_tenth_peak_j) {
      p_.first_above_row = k;
    }
  }
  const EnergyProfile& profile() const { return p_; }

 private:
  int64_t tenth_;
  EnergyProfile p_;
};

// Per bucket of rows, the rows holding each series' minimum and maximum.
class BucketExtremes {
 public:
  BucketExtremes(size_t series, int64_t rows)
      : rows_(rows), lo_(series), hi_(series), lo_v_(series), hi_v_(series) {}
  void Add(int64_t k, const std::vector<double>& values) {
    const int64_t b = k * TrajectoryDigest::kSeriesBuckets / std::max<int64_t>(rows_, 1);
    if (b != bucket_) {
      Close();
      bucket_ = b;
      std::fill(lo_.begin(), lo_.end(), k);
      std::fill(hi_.begin(), hi_.end(), k);
      lo_v_ = values;
      hi_v_ = values;
      return;
    }
    for (size_t s = 0; s < values.size(); ++s) {
      if (values[s] < lo_v_[s]) lo_v_[s] = values[s], lo_[s] = k;
      if (values[s] > hi_v_[s]) hi_v_[s] = values[s], hi_[s] = k;
    }
  }
  // The kept rows, ascending, with the first and the last.
  std::vector<int64_t> Finish() {
    Close();
    if (keep_.empty() || keep_.front() != 0) keep_.insert(keep_.begin(), 0);
    if (keep_.back() != rows_ - 1) keep_.push_back(rows_ - 1);
    return keep_;
  }

 private:
  void Close() {
    if (bucket_ < 0) return;
    // At most 2 x series rows a bucket, all after the previous buckets' rows.
    const size_t begin = keep_.size();
    keep_.insert(keep_.end(), lo_.begin(), lo_.end());
    keep_.insert(keep_.end(), hi_.begin(), hi_.end());
    std::sort(keep_.begin() + static_cast<std::ptrdiff_t>(begin), keep_.end());
    keep_.erase(std::unique(keep_.begin() + static_cast<std::ptrdiff_t>(begin), keep_.end()),
                keep_.end());
  }
  int64_t rows_, bucket_ = -1;
  std::vector<int64_t> lo_, hi_, keep_;
  std::vector<double> lo_v_, hi_v_;
};

}  // namespace

EnergyProfile EnergyProfile::Of(const std::vector<double>& energy_j) {
  ProfileBuilder b(static_cast<int64_t>(energy_j.size()));
  for (size_t k = 0; k < energy_j.size(); ++k) b.Add(static_cast<int64_t>(k), energy_j[k]);
  return b.profile();
}

TrajectoryDigest TrajectoryDigest::Read(const std::string& path, bool with_series) {
  TrajectoryReader in(path);
  TrajectoryDigest d;
  d.modes = in.modes();
  d.pairs = in.pairs();
  // Rows appended after this count (a plant still writing) are left out of every pass.
  d.rows = in.CountRows();
  const int64_t total = d.rows;
  const auto r = static_cast<Eigen::Index>(d.modes), n = static_cast<Eigen::Index>(d.pairs);
  ProfileBuilder profile(total);
  d.identify_rows = std::min(total, kMaxIdentifyRows);
  d.states.resize(2 * r, d.identify_rows);
  d.forces.resize(n, std::max<int64_t>(0, d.identify_rows - 1));
  d.series_decimated = with_series && total > kMaxSeriesRows;
  if (with_series) {
    d.modal.assign(static_cast<size_t>(r), {});
    d.force.assign(static_cast<size_t>(n), {});
  }
  auto add_series = [&](std::span<const double> row) {
    d.time_s.push_back(row[1]);
    d.energy_j.push_back(row[2]);
    for (Eigen::Index i = 0; i < r; ++i) d.modal[static_cast<size_t>(i)].push_back(row[3 + i]);
    for (Eigen::Index i = 0; i < n; ++i) {
      d.force[static_cast<size_t>(i)].push_back(row[3 + 2 * r + i]);
    }
  };
  BucketExtremes extremes(static_cast<size_t>(1 + r + n), total);
  std::vector<double> values(static_cast<size_t>(1 + r + n));
  in.ForEachRow([&](int64_t k, std::span<const double> row) {
    if (k >= total) return;
    profile.Add(k, row[2]);
    if (k < d.identify_rows) {
      for (Eigen::Index i = 0; i < 2 * r; ++i) d.states(i, k) = row[3 + i];
      if (k + 1 < d.identify_rows) {
        for (Eigen::Index i = 0; i < n; ++i) d.forces(i, k) = row[3 + 2 * r + i];
      }
    }
    if (!with_series) return;
    if (!d.series_decimated) {
      add_series(row);
      return;
    }
    values[0] = row[2];
    for (Eigen::Index i = 0; i < r; ++i) values[static_cast<size_t>(1 + i)] = row[3 + i];
    for (Eigen::Index i = 0; i < n; ++i)
      values[static_cast<size_t>(1 + r + i)] = row[3 + 2 * r + i];
    extremes.Add(k, values);
  });
  d.partial_rows = in.partial_rows();
  d.energy = profile.profile();
  if (d.series_decimated) {
    const std::vector<int64_t> keep = extremes.Finish();
    size_t next = 0;
    in.ForEachRow([&](int64_t k, std::span<const double> row) {
      if (next < keep.size() && k == keep[next]) {
        add_series(row);
        ++next;
      }
    });
  }
  return d;
}

}  // namespace dofc::nodes
