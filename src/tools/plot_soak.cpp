// Plots a soak_monitor CSV to a PNG (resident memory, CPU, per-frame latency against time) and
// prints the trends after the warm-up: the least-squares slopes of memory and latency, checked
// against optional bounds (exit status 1 when one is exceeded).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <kinect_mapping/image_io.h>

#include "command_line.h"

using namespace kinect_mapping;

namespace
{
struct Options
{
  std::string input, output;
  double warmup = 120.0;  // s
  double max_rss_slope = -1.0;      // MB/min; negative = not checked
  double max_latency_slope = -1.0;  // ms/min
};

const char* const kUsage =
    "Usage: plot_soak INPUT.csv [--output FILE.png] [--warmup S] [--max-rss-slope MB_PER_MIN]\n"
    "                 [--max-latency-slope MS_PER_MIN]\n"
    "\n"
    "Reads soak_monitor's CSV, writes the plot and prints the slopes of rss_mb and latency_mean_ms\n"
    "over the rows after the warm-up, the time the simulated room takes to be mapped.\n"
    "\n"
    "Options:\n";
const char* const kEpilogue =
    "\n"
    "Exit status: 0 success, 1 bad input or a slope above its bound, 2 bad command line.\n";

Options parse(int argc, char** argv)
{
  Options options;
  const std::vector<std::string> inputs =
      CommandLine(kUsage,
                  {Flag::text("--output", "FILE.png", "the plot (default: INPUT with .png)", &options.output),
                   Flag::number("--warmup", "S", "seconds left out of the slopes (default 120)", &options.warmup),
                   Flag::number("--max-rss-slope", "MB_PER_MIN",
                                "exit 1 when the slope of rss_mb is above it\n"
                                "(default: not checked)",
                                &options.max_rss_slope),
                   Flag::number("--max-latency-slope", "MS_PER_MIN",
                                "exit 1 when the slope of latency_mean_ms is above\n"
                                "it (default: not checked)",
                                &options.max_latency_slope)},
                  kEpilogue, 34)
          .allowArguments()
          .parse(argc, argv);
  if (inputs.size() > 1) throw UsageError("one input file only");
  if (inputs.empty()) throw UsageError("no input CSV");
  options.input = inputs[0];
  if (options.output.empty())
  {
    const size_t dot = options.input.find_last_of('.');
    options.output = (dot == std::string::npos ? options.input : options.input.substr(0, dot)) + ".png";
  }
  return options;
}

// Columns of the CSV by name.
using Table = std::map<std::string, std::vector<double>>;

bool readCsv(const std::string& path, Table* table, std::string* error)
{
  std::ifstream in(path);
  if (!in)
  {
    *error = "cannot read " + path;
    return false;
  }
  std::string line;
  if (!std::getline(in, line))
  {
    *error = path + " is empty";
    return false;
  }
  std::vector<std::string> names;
  {
    std::istringstream header(line);
    std::string name;
    while (std::getline(header, name, ',')) names.push_back(name);
  }
  for (int row = 2; std::getline(in, line); ++row)
  {
    if (line.empty()) continue;
    std::istringstream fields(line);
    std::string field;
    size_t column = 0;
    for (; std::getline(fields, field, ',') && column < names.size(); ++column)
    {
      char* end = nullptr;
      const double value = std::strtod(field.c_str(), &end);
      if (end == field.c_str())
      {
        *error = path + ":" + std::to_string(row) + ": '" + field + "' is not a number";
        return false;
      }
      (*table)[names[column]].push_back(value);
    }
    if (column != names.size())
    {
      *error = path + ":" + std::to_string(row) + ": " + std::to_string(column) + " fields, the header has " +
               std::to_string(names.size());
      return false;
    }
  }
  for (const char* required : {"elapsed_s", "rss_mb", "cpu_percent", "latency_mean_ms", "latency_p95_ms"})
    if (!table->count(required))
    {
      *error = path + " has no column " + required;
      return false;
    }
  return true;
}

// Least-squares slope of y against x over the points with x >= from; NaN with fewer than 3.
double slope(const std::vector<double>& x, const std::vector<double>& y, double from)
{
  double n = 0, sx = 0, sy = 0, sxx = 0, sxy = 0;
  for (size_t i = 0; i < x.size() && i < y.size(); ++i)
  {
    if (x[i] < from) continue;
    n += 1;
    sx += x[i];
    sy += y[i];
    sxx += x[i] * x[i];
    sxy += x[i] * y[i];
  }
  const double denominator = n * sxx - sx * sx;
  if (n < 3 || denominator <= 0) return std::nan("");
  return (n * sxy - sx * sy) / denominator;
}

// A "nice" tick step (1, 2 or 5 times a power of ten) for about `count` ticks over `range`.
double tickStep(double range, int count)
{
  const double raw = range / count;
  const double power = std::pow(10.0, std::floor(std::log10(raw)));
  for (const double m : {1.0, 2.0, 5.0, 10.0})
    if (raw <= m * power) return m * power;
  return 10.0 * power;
}

std::string number(double value)
{
  char text[32];
  std::snprintf(text, sizeof text, std::fabs(value) >= 100 || value == std::floor(value) ? "%.0f" : "%.1f", value);
  return text;
}

struct Series
{
  const std::vector<double>* values;
  Rgb color;
  std::string label;
};

// One panel: the series against time in the rectangle (x0, y0)-(x1, y1), y from 0.
void drawPanel(Canvas& canvas, int x0, int y0, int x1, int y1, const std::vector<double>& time,
               const std::vector<Series>& series, const std::string& title, double warmup)
{
  const Rgb axis{0, 0, 0}, grid{225, 225, 225};
  double t_max = time.empty() ? 1.0 : std::max(1.0, time.back());
  double y_max = 0.0;
  for (const Series& s : series)
    for (const double v : *s.values)
      if (std::isfinite(v)) y_max = std::max(y_max, v);
  y_max = y_max > 0 ? y_max * 1.1 : 1.0;
  const auto px = [&](double t) { return x0 + static_cast<int>(std::lround((x1 - x0) * t / t_max)); };
  const auto py = [&](double v) { return y1 - static_cast<int>(std::lround((y1 - y0) * v / y_max)); };

  const double y_step = tickStep(y_max, 5);
  for (double v = 0; v <= y_max; v += y_step)
  {
    canvas.line(x0, py(v), x1, py(v), grid);
    const std::string label = number(v);
    canvas.text(x0 - 6 - Canvas::textWidth(label), py(v) - 4, label, axis);
  }
  const double t_step = tickStep(t_max / 60.0, 8) * 60.0;  // whole minutes where it can
  for (double t = 0; t <= t_max; t += t_step)
  {
    canvas.line(px(t), y0, px(t), y1, grid);
    const std::string label = number(t / 60.0);
    canvas.text(px(t) - Canvas::textWidth(label) / 2, y1 + 6, label, axis);
  }
  if (warmup > 0 && warmup < t_max)
    for (int y = y0; y < y1; y += 6) canvas.line(px(warmup), y, px(warmup), y + 2, Rgb{150, 150, 150});
  canvas.rectOutline(x0, y0, x1, y1, axis);
  canvas.text(x0, y0 - 20, title, axis, 2);

  int legend_x = x1 - 10;
  for (auto s = series.rbegin(); s != series.rend(); ++s)
  {
    legend_x -= Canvas::textWidth(s->label) + 24;
    canvas.fillRect(legend_x, y0 - 14, legend_x + 12, y0 - 8, s->color);
    canvas.text(legend_x + 16, y0 - 16, s->label, axis);
  }
  for (const Series& s : series)
    for (size_t i = 1; i < time.size() && i < s.values->size(); ++i)
      canvas.line(px(time[i - 1]), py((*s.values)[i - 1]), px(time[i]), py((*s.values)[i]), s.color, 2);
}
}  // namespace

int main(int argc, char** argv)
{
  Options options;
  if (!parseCommandLine("plot_soak", argc, argv, parse, &options)) return 2;
  Table table;
  std::string error;
  if (!readCsv(options.input, &table, &error))
  {
    std::fprintf(stderr, "plot_soak: %s\n", error.c_str());
    return 1;
  }
  const std::vector<double>& time = table["elapsed_s"];
  if (time.size() < 2)
  {
    std::fprintf(stderr, "plot_soak: %s has %zu rows, too few to plot\n", options.input.c_str(), time.size());
    return 1;
  }

  Canvas canvas(1000, 900);
  const int left = 80, right = 970;
  drawPanel(canvas, left, 50, right, 270, time,
            {{&table["rss_mb"], {200, 40, 40}, "resident memory (MB)"},
             {table.count("map_mb") ? &table["map_mb"] : &table["rss_mb"], {40, 120, 200}, "map (MB)"}},
            "Memory", options.warmup);
  drawPanel(canvas, left, 340, right, 560, time, {{&table["cpu_percent"], {40, 150, 60}, "CPU (% of a core)"}}, "CPU",
            options.warmup);
  drawPanel(canvas, left, 630, right, 850, time,
            {{&table["latency_mean_ms"], {120, 60, 180}, "mean"}, {&table["latency_p95_ms"], {230, 140, 20}, "95th percentile"}},
            "Per-frame latency (ms)", options.warmup);
  canvas.text(right - Canvas::textWidth("minutes"), 875, "minutes", Rgb{0, 0, 0});
  try
  {
    canvas.writePng(options.output);
  }
  catch (const std::exception& e)
  {
    std::fprintf(stderr, "plot_soak: %s\n", e.what());
    return 1;
  }

  // Slopes per minute after the warm-up.
  const double rss_slope = 60.0 * slope(time, table["rss_mb"], options.warmup);
  const double latency_slope = 60.0 * slope(time, table["latency_mean_ms"], options.warmup);
  std::printf("plot_soak: %zu samples over %.1f min; after %.0f s of warm-up: resident memory %+.3f MB/min, "
              "mean latency %+.3f ms/min; plot %s\n",
              time.size(), time.back() / 60.0, options.warmup, rss_slope, latency_slope, options.output.c_str());
  int status = 0;
  if (options.max_rss_slope >= 0 && !(rss_slope <= options.max_rss_slope))
  {
    std::printf("plot_soak: FAIL: resident memory grows %.3f MB/min (bound %.3f)\n", rss_slope, options.max_rss_slope);
    status = 1;
  }
  if (options.max_latency_slope >= 0 && !(latency_slope <= options.max_latency_slope))
  {
    std::printf("plot_soak: FAIL: mean latency grows %.3f ms/min (bound %.3f)\n", latency_slope,
                options.max_latency_slope);
    status = 1;
  }
  return status;
}
