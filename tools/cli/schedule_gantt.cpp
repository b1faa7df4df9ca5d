#include "tools/cli/schedule_gantt.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace platehand::tools {

namespace sched = fsm::scheduler;

namespace {
// Distinct, print-safe colours (BGR), cycled for large batches.
cv::Scalar plate_colour(int p) {
  static const cv::Scalar kColours[] = {{180, 119, 31}, {14, 127, 255}, {44, 160, 44},  {40, 39, 214},  {189, 103, 148},
                                        {75, 86, 140},  {194, 119, 227}, {127, 127, 127}, {34, 189, 188}, {207, 190, 23}};
  return kColours[static_cast<std::size_t>(p) % (sizeof(kColours) / sizeof(kColours[0]))];
}
}  // namespace

void write_gantt_png(const std::string& path, const sched::LabModel& lab, const sched::Batch& batch,
                     const sched::ScheduleResult& schedule, const std::string& title) {
  std::vector<sched::SiteIndex> rows;  // processors, in the lab's order
  for (std::size_t s = 0; s < lab.sites.size(); ++s)
    if (lab.sites[s].kind == sched::SiteKind::kProcessor) rows.push_back(static_cast<sched::SiteIndex>(s));
  const int label_w = 190, plot_w = 1200, row_h = 38, top = 56, legend_h = 30;
  const int height = top + row_h * static_cast<int>(rows.size() + 1) + 40 + legend_h;
  cv::Mat img(height, label_w + plot_w + 20, CV_8UC3, cv::Scalar(255, 255, 255));
  const double span_min = std::max(1.0, schedule.makespan_s / 60.0);
  auto x_of = [&](double t_s) { return label_w + static_cast<int>(std::lround(plot_w * (t_s / 60.0) / span_min)); };
  const int font = cv::FONT_HERSHEY_SIMPLEX;
  cv::putText(img, title, {10, 24}, font, 0.6, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  // Rows: the robot first, then each processor.
  auto row_y = [&](int r) { return top + r * row_h; };
  cv::putText(img, "robot", {10, row_y(0) + 24}, font, 0.5, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  for (std::size_t r = 0; r < rows.size(); ++r)
    cv::putText(img, lab.sites[static_cast<std::size_t>(rows[r])].name, {10, row_y(static_cast<int>(r) + 1) + 24}, font, 0.5,
                cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  const int axis_y = row_y(static_cast<int>(rows.size()) + 1) + 4;
  // Minute ticks: a round step giving about ten labels.
  const double steps[] = {1, 2, 5, 10, 15, 20, 30, 60, 120};
  double step = steps[0];
  for (const double s : steps)
    if (span_min / s <= 12) {
      step = s;
      break;
    }
  for (double m = 0; m <= span_min + 1e-9; m += step) {
    const int x = x_of(m * 60.0);
    cv::line(img, {x, top - 4}, {x, axis_y}, cv::Scalar(225, 225, 225), 1);
    cv::putText(img, std::to_string(static_cast<int>(m)), {x - 8, axis_y + 18}, font, 0.45, cv::Scalar(60, 60, 60), 1, cv::LINE_AA);
  }
  cv::putText(img, "simulated minutes", {label_w + plot_w / 2 - 70, axis_y + 36}, font, 0.45, cv::Scalar(60, 60, 60), 1, cv::LINE_AA);
  auto bar = [&](int row, double t0, double t1, int plate, bool waiting) {
    const int x0 = x_of(t0), x1 = std::max(x_of(t1), x0 + 1), y = row_y(row) + 6;
    if (waiting) {
      cv::rectangle(img, {x0, y + 12}, {x1, y + 16}, cv::Scalar(200, 200, 200), cv::FILLED);
      return;
    }
    cv::rectangle(img, {x0, y}, {x1, y + row_h - 12}, plate_colour(plate), cv::FILLED);
    cv::rectangle(img, {x0, y}, {x1, y + row_h - 12}, cv::Scalar(255, 255, 255), 1);
  };
  for (const sched::Transfer& t : schedule.transfers) {
    // The robot: its drive, dock and look, a wait for the run (grey), then the touch if it
    // must, pick, drive and place.
    const double resume = std::max(t.arrive_s, t.ready_s);
    bar(0, t.start_s, t.arrive_s, t.plate, false);
    if (resume > t.arrive_s) bar(0, t.arrive_s, resume, t.plate, true);
    bar(0, resume, t.end_s, t.plate, false);
    const double run = lab.sites[static_cast<std::size_t>(t.to)].run_s;
    const auto row = std::find(rows.begin(), rows.end(), t.to);
    if (row != rows.end() && run > 0) bar(1 + static_cast<int>(row - rows.begin()), t.end_s, t.end_s + run, t.plate, false);
  }
  // Legend: each plate's colour and id.
  int lx = label_w, ly = height - 12;
  for (std::size_t p = 0; p < batch.plates.size() && lx < label_w + plot_w - 60; ++p) {
    cv::rectangle(img, {lx, ly - 12}, {lx + 14, ly}, plate_colour(static_cast<int>(p)), cv::FILLED);
    cv::putText(img, batch.plates[p].id, {lx + 18, ly}, font, 0.45, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    lx += 80;
  }
  if (!cv::imwrite(path, img)) throw std::runtime_error("cannot write " + path);
}

}  // namespace platehand::tools
