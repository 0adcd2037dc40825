// Every figure the renderers draw keeps its text inside the figure. A text's width is
// estimated from its characters: count × font size × 0.6, which is wider than the average
// glyph of a sans-serif font, so a text that passes here is not clipped in a browser.
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <optional>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "experiments/render/svg.hpp"
#include "experiments/reproduce.hpp"
#include "sim/map.hpp"

namespace {

using namespace sanrl::experiments;

constexpr double k_char_width = 0.6;  // of the font size

// An attribute's text in a tag (` name="…"`), if it is there. Plain string search: the
// renderers write one attribute per name, always double-quoted.
std::optional<std::string> attribute_text(const std::string& tag, const std::string& name) {
  const std::string key = name + "=\"";
  for (auto at = tag.find(key); at != std::string::npos; at = tag.find(key, at + 1)) {
    if (at == 0 || (tag[at - 1] != ' ' && tag[at - 1] != '\n' && tag[at - 1] != '\t')) continue;
    const auto begin = at + key.size(), end = tag.find('"', begin);
    if (end == std::string::npos) return std::nullopt;
    return tag.substr(begin, end - begin);
  }
  return std::nullopt;
}

std::optional<double> attribute(const std::string& tag, const std::string& name) {
  const auto text = attribute_text(tag, name);
  if (!text) return std::nullopt;
  return std::stod(*text);
}

std::string string_attribute(const std::string& tag, const std::string& name) {
  return attribute_text(tag, name).value_or("");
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
  const auto root_at = svg.find("<svg");
  const auto root_end = root_at == std::string::npos ? std::string::npos : svg.find('>', root_at);
  if (root_end == std::string::npos) return {"no <svg> element"};
  const std::string root_tag = svg.substr(root_at, root_end + 1 - root_at);
  const double width = attribute(root_tag, "width").value_or(0), height = attribute(root_tag, "height").value_or(0);
  const double base_size = attribute(root_tag, "font-size").value_or(16);
  for (auto at = svg.find("<text", root_end); at != std::string::npos; at = svg.find("<text", at + 1)) {
    const auto tag_end = svg.find('>', at), close = svg.find("</text>", at);
    if (tag_end == std::string::npos || close == std::string::npos || close < tag_end) {
      out.push_back("a <text> element that does not close");
      break;
    }
    const std::string tag = svg.substr(at, tag_end + 1 - at), content = svg.substr(tag_end + 1, close - tag_end - 1);
    const double size = attribute(tag, "font-size").value_or(base_size);
    const double w = static_cast<double>(characters(content)) * size * k_char_width;
    const std::string anchor = string_attribute(tag, "text-anchor");
    const double before = anchor == "middle" ? w / 2 : anchor == "end" ? w : 0.0;  // of the anchor point
    const double after = w - before;
    double x = 0, y = 0;
    bool vertical = false;
    const std::string transform = string_attribute(tag, "transform");
    if (const auto t = transform.find("translate("); t != std::string::npos) {
      char* rest = nullptr;
      x = std::strtod(transform.c_str() + t + 10, &rest);
      while (*rest == ',' || *rest == ' ') ++rest;
      y = std::strtod(rest, nullptr);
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
  for (const auto& request : {ReproduceRequest{"navigation", paper, true, true, {}}, ReproduceRequest{"office", {}, true, true, {}},
                              ReproduceRequest{"jobs", {}, false, true, {}}}) {
    for (const auto& [name, contents] : reproduce(request, o).files)
      if (name.ends_with(".svg")) {
        expect_fits(request.domain + "/" + name, contents);
        ++figures;
      }
  }
  EXPECT_EQ(figures, 8U + 4U + 2U);  // navigation 6 + its study 2; office 2 + 2; jobs 2
}

}  // namespace
