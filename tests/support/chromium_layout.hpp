#pragma once
// Figures checked as a reader sees them (issue 18): the page rendered by headless Chromium
// (Debian's chromium, no network, a fresh profile), a script appended to a copy of the page
// measures every figure's <text> elements (getBoundingClientRect: the rendered boxes, rotation
// included) and lists what each figure draws; a full-page screenshot is kept as an artefact.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "process_runner.hpp"

namespace dofc::testing {

/// The checks' script: result JSON into <pre id="layout-result">.
/// figures[]: {id, texts, series [{name, points, style}], markers {series: count}, bars
/// [{category, series, value}], events [lane], overflow_labels [text], overflow_bars}; problems[]:
/// {figure, kind: "leaves" | "overlap", text(s), boxes}; height: the page's.
inline constexpr char kLayoutScript[] = R"JS(
<script>
(function () {
  const out = {figures: [], problems: [], height: 0};
  const box = (r) => [Math.round(r.left * 10) / 10, Math.round(r.top * 10) / 10,
                      Math.round(r.right * 10) / 10, Math.round(r.bottom * 10) / 10];
  for (const svg of document.querySelectorAll('svg.figure')) {
    const f = svg.getBoundingClientRect();
    const texts = Array.from(svg.querySelectorAll('text'))
                      .filter((t) => t.textContent.trim() !== '')
                      .map((t) => ({t: t.textContent, r: t.getBoundingClientRect()}));
    for (const a of texts) {
      if (a.r.left < f.left - 0.5 || a.r.top < f.top - 0.5 || a.r.right > f.right + 0.5 ||
          a.r.bottom > f.bottom + 0.5) {
        out.problems.push({figure: svg.id, kind: 'leaves', text: a.t, box: box(a.r),
                           figure_box: box(f)});
      }
    }
    for (let i = 0; i < texts.length; ++i) {
      for (let j = i + 1; j < texts.length; ++j) {
        const a = texts[i].r, b = texts[j].r;
        const ix = Math.min(a.right, b.right) - Math.max(a.left, b.left);
        const iy = Math.min(a.bottom, b.bottom) - Math.max(a.top, b.top);
        if (ix > 0.5 && iy > 0.5) {
          out.problems.push({figure: svg.id, kind: 'overlap', text: texts[i].t,
                             other: texts[j].t, box: box(a), other_box: box(b)});
        }
      }
    }
    const markers = {};
    for (const c of svg.querySelectorAll('circle.marker')) {
      const s = c.getAttribute('data-series') || '';
      markers[s] = (markers[s] || 0) + 1;
    }
    out.figures.push({
      id: svg.id,
      texts: texts.length,
      series: Array.from(svg.querySelectorAll('polyline.series')).map((p) => ({
        name: p.getAttribute('data-name'), points: Number(p.getAttribute('data-points')),
        style: p.getAttribute('data-style') || 'line'})),
      markers: markers,
      bars: Array.from(svg.querySelectorAll('rect.bar')).map((b) => ({
        category: b.getAttribute('data-category'), series: b.getAttribute('data-series'),
        value: Number(b.getAttribute('data-value') || b.getAttribute('data-count'))})),
      events: Array.from(svg.querySelectorAll('g.event')).map((g) => g.getAttribute('data-lane')),
      vmarkers: svg.querySelectorAll('g.vmarker').length,
      overflow_labels: Array.from(svg.querySelectorAll('.overflow-label')).map((t) => t.textContent),
      overflow_bars: svg.querySelectorAll('rect.bar[data-overflow]').length,
      caption: (svg.querySelector('text.caption') || {textContent: ''}).textContent,
    });
  }
  out.height = Math.ceil(document.documentElement.scrollHeight);
  const pre = document.createElement('pre');
  pre.id = 'layout-result';
  pre.textContent = JSON.stringify(out);
  document.body.appendChild(pre);
})();
</script>
)JS";

inline std::vector<std::string> ChromiumFlags(const std::filesystem::path& profile) {
  return {"--headless",
          "--no-sandbox",
          "--disable-gpu",
          "--disable-background-networking",
          "--disable-component-update",
          "--disable-sync",
          "--no-first-run",
          "--hide-scrollbars",
          "--proxy-server=127.0.0.1:9",
          "--host-resolver-rules=MAP * ~NOTFOUND",
          "--user-data-dir=" + profile.string()};
}

/// Renders `html` in Chromium and returns the layout result (null on failure, with a gtest
/// failure); writes a full-page screenshot to `screenshot`. `work` is a scratch directory.
inline nlohmann::json CheckLayout(const std::filesystem::path& html,
                                  const std::filesystem::path& screenshot,
                                  const std::filesystem::path& work) {
  namespace fs = std::filesystem;
  fs::create_directories(work);
  std::ifstream in(html);
  std::stringstream ss;
  ss << in.rdbuf();
  std::string page = ss.str();
  const auto at = page.rfind("</body>");
  page.insert(at == std::string::npos ? page.size() : at, kLayoutScript);
  const fs::path probe = work / ("probe-" + html.filename().string());
  std::ofstream(probe) << page;
  auto args = ChromiumFlags(work / "profile-dom");
  args.insert(args.end(), {"--window-size=1200,900", "--dump-dom", "file://" + probe.string()});
  const RunResult dom = RunBinary("/usr/bin/chromium", args, std::chrono::seconds(120));
  if (dom.exit_code != 0) {
    ADD_FAILURE() << "chromium --dump-dom " << probe << ": " << dom;
    return nullptr;
  }
  const std::string open = "<pre id=\"layout-result\">";
  const auto from = dom.out.find(open);
  const auto to = dom.out.find("</pre>", from);
  if (from == std::string::npos || to == std::string::npos) {
    ADD_FAILURE() << "no layout result in the rendered page of " << html;
    return nullptr;
  }
  std::string text = dom.out.substr(from + open.size(), to - from - open.size());
  for (const auto& [entity, ch] : std::vector<std::pair<std::string, std::string>>{
           {"&lt;", "<"}, {"&gt;", ">"}, {"&quot;", "\""}, {"&#39;", "'"}, {"&amp;", "&"}}) {
    for (size_t p = text.find(entity); p != std::string::npos; p = text.find(entity, p + 1)) {
      text.replace(p, entity.size(), ch);
    }
  }
  nlohmann::json result = nlohmann::json::parse(text);
  // The whole page in one screenshot, kept for a person to look at.
  fs::create_directories(screenshot.parent_path());
  const int height = std::clamp(result.value("height", 2000), 600, 30000);
  auto shot_args = ChromiumFlags(work / "profile-shot");
  shot_args.insert(shot_args.end(),
                   {"--window-size=1200," + std::to_string(height),
                    "--screenshot=" + screenshot.string(), "file://" + html.string()});
  const RunResult shot = RunBinary("/usr/bin/chromium", shot_args, std::chrono::seconds(120));
  EXPECT_EQ(shot.exit_code, 0) << shot;
  EXPECT_TRUE(fs::exists(screenshot)) << screenshot;
  return result;
}

/// The figure `id` of a layout result, or null.
inline nlohmann::json Figure(const nlohmann::json& layout, const std::string& id) {
  for (const auto& f : layout.value("figures", nlohmann::json::array())) {
    if (f.value("id", std::string()) == id) return f;
  }
  return nullptr;
}

/// The series names a figure draws (polylines with at least one point).
inline std::vector<std::string> DrawnSeries(const nlohmann::json& figure) {
  std::vector<std::string> names;
  if (!figure.is_object()) return names;
  for (const auto& s : figure["series"]) {
    if (s.value("points", 0) > 0) names.push_back(s.value("name", std::string()));
  }
  return names;
}

/// Where tests keep their screenshots: DOFC_ARTEFACT_DIR/<test suite>/<test>/ (not removed).
inline std::filesystem::path ArtefactDir() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  return std::filesystem::path(DOFC_ARTEFACT_DIR) / info->test_suite_name() / info->name();
}

}  // namespace dofc::testing
