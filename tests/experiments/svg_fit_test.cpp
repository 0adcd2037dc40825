// Every figure the renderers draw keeps its text inside the figure. A text's width is
// estimated from its characters: count × font size × 0.6, which is wider than the average
// glyph of a sans-serif font, so a text that passes here is not clipped in a browser.
#include <algorithm>
#include <cmath>
#include <optional>
#include <regex>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "experiments/render/svg.hpp"
#include "experiments/reproduce.hpp"
#include "sim/map.hpp"

namespace {

using namespace sanrl::experiments;

constexpr double k_char_width = 0.6;  // of the font size

std::optional<double> attribute(const std::string& tag, const std::string& name) {
  const std::regex re("\\s" + name + "=\"([^\"]*)\"");
  std::smatch m;
  if (!std::regex_search(tag, m, re)) return std::nullopt;
  return std::stod(m[1].str());
}

std::string string_attribute(const std::string& tag, const std::string& name) {
  const std::regex re("\\s" + name + "=\"([^\"]*)\"");
  std::smatch m;
  return std::regex_search(tag, m, re) ? m[1].str() : "";
}

// Characters as a reader sees them: entities are one, UTF-8 sequences are one.
std::size_t characters(const std::string& s) {
  std::size_t n = 0;
  for (std::size_t i = 0; i < s.size(); ++i) {
    const auto c = static_cast<unsigned char>(s[i]);
    if (c == '&') {
      const auto end = s.find(';', i);
      if (end != std::string::npos) i = end;
    } else if ((c & 0xC0) == 0x80) {
      continue;  // a continuation byte
    }
    ++n;
  }
  return n;
}

// Every <text> of the figure, each a failure message when it sticks out.
std::vector<std::string> overflows(const std::string& svg) {
  std::vector<std::string> out;
  std::smatch root;
  if (!std::regex_search(svg, root, std::regex("<svg[^>]*>"))) return {"no <svg> element"};
  const std::string root_tag = root.str();
  const double width = attribute(root_tag, "width").value_or(0), height = attribute(root_tag, "height").value_or(0);
  const double base_size = attribute(root_tag, "font-size").value_or(16);
  const std::regex text_re("(<text[^>]*>)([^<]*)</text>");
  for (auto it = std::sregex_iterator(svg.begin(), svg.end(), text_re); it != std::sregex_iterator(); ++it) {
    const std::string tag = (*it)[1].str(), content = (*it)[2].str();
    const double size = attribute(tag, "font-size").value_or(base_size);
    const double w = static_cast<double>(characters(content)) * size * k_char_width;
    const std::string anchor = string_attribute(tag, "text-anchor");
    const double before = anchor == "middle" ? w / 2 : anchor == "end" ? w : 0.0;  // of the anchor point
    const double after = w - before;
    double x = 0, y = 0;
    bool vertical = false;
    std::smatch t;
    const std::string transform = string_attribute(tag, "transform");
    if (std::regex_search(transform, t, std::regex("translate\\(([-0-9.]+),\\s*([-0-9.]+)\\)"))) {
      x = std::stod(t[1].str());
      y = std::stod(t[2].str());
      vertical = transform.find("rotate(-90)") != std::string::npos;
    } else {
      x = attribute(tag, "x").value_or(0);
      y = attribute(tag, "y").value_or(0);
    }
    bool fits = true;
    if (vertical)  // rotated a quarter turn: the text runs up from y
      fits = y + before <= height && y - after >= 0 && x - size >= 0 && x <= width;
    else
      fits = x - before >= 0 && x + after <= width && y - size >= 0 && y <= height;
    if (!fits)
      out.push_back("\"" + content + "\" at (" + std::to_string(x) + ", " + std::to_string(y) + "), about " +
                    std::to_string(w) + " px wide, in a figure of " + std::to_string(width) + " x " +
                    std::to_string(height));
  }
  return out;
}

void expect_fits(const std::string& name, const std::string& svg) {
  EXPECT_NE(svg.find("<text"), std::string::npos) << name;
  for (const auto& o : overflows(svg)) ADD_FAILURE() << name << ": " << o;
}

TEST(SvgFit, TheCheckSeesTodaysClippedLegend) {
  // The legend column of the old layout: text from x = 614 in a 760 px figure.
  const std::string clipped =
      "<svg width=\"760\" height=\"460\" font-size=\"12\">\n<text x=\"614\" y=\"54\">san-rl-vector (at 1:1 it learns "
      "what san-rl learns)</text>\n</svg>\n";
  EXPECT_EQ(overflows(clipped).size(), 1U);
  const std::string fitting = "<svg width=\"760\" height=\"460\" font-size=\"12\">\n<text x=\"614\" y=\"54\">san-rl"
                              "</text>\n<text x=\"380\" y=\"20\" text-anchor=\"middle\">&lt;title&gt;</text>\n</svg>\n";
  EXPECT_TRUE(overflows(fitting).empty());
}

TEST(SvgFit, ALineChartMakesRoomForItsLongestLabelAndTitle) {
  svg::Chart c{std::string(140, 't'), "x", "y", {}, {{std::string(90, 'l'), -0.5, "#555555"}}, 0.5, std::string(60, 'm')};
  c.series.push_back({std::string(120, 's'), {0, 1}, {-1, 0}, {}, {}, "#1f77b4", false, true});
  expect_fits("chart", svg::line_chart(c));
}

TEST(SvgFit, AMapFigureMakesRoomForItsLongestLabel) {
  const auto map = *sanrl::sim::builtin_map("paper");
  expect_fits("map", svg::map_figure(std::string(100, 't'), map, {{std::string(150, 'p'), {{0, 0}, {5, 5}}, {}, "#d62728"}}));
}

// Every figure `sanrl reproduce` writes, on a short run of each domain.
TEST(SvgFit, EveryFigureOfEveryDomainFits) {
  ReproduceOptions o;
  o.runs = 3;
  o.train_episodes = 20;
  o.tests_per_episode = 2;
  o.policy_episodes = 100;
  o.before_episodes = 5;
  o.transfer_episodes = 3;
  o.sweep_episodes = 2;
  o.study_episodes = 2;
  const auto paper = *sanrl::sim::builtin_map("paper");
  std::size_t figures = 0;
  for (const auto& request : {ReproduceRequest{"navigation", paper, true, true}, ReproduceRequest{"office", {}, true, true},
                              ReproduceRequest{"jobs", {}, false, true}}) {
    for (const auto& [name, contents] : reproduce(request, o).files)
      if (name.ends_with(".svg")) {
        expect_fits(request.domain + "/" + name, contents);
        ++figures;
      }
  }
  EXPECT_EQ(figures, 8U + 4U + 2U);  // navigation 6 + its study 2; office 2 + 2; jobs 2
}

}  // namespace
