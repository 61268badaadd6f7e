// The stereo benchmark (issue 21; bench/stereo drives it): per camera and per frame,
// debayer + rectify of a 744x480 Bayer GRBG frame by our robot path, by Debian's
// image_proc::Processor and by plain OpenCV; then disparity and cloud for the pair with
// stereo_image_proc::StereoProcessor (BM, SGBM; ranges 160 and 64; half resolution).
// All in one process, on the same frames, with OpenCV's default threads and with
// cv::setNumThreads(1), the cases interleaved within each run. No ROS master needed.
//
//   stereo_bench --dir DIR [--runs 5] [--frames 100] [--json FILE] [--threads both|default|1]
//
// DIR: rig_render room's output (left.png, right.png: Bayer GRBG; left.yaml, right.yaml:
// camera_calibration_parsers YAML; left_depth.png: true depth, mm, for the quality check).
// Per frame: wall time (steady_clock) and process CPU time (CLOCK_PROCESS_CPUTIME_ID: all
// of OpenCV's worker threads). Per run and case: the median over the frames; the table
// gives medians over the runs, and ratios computed within each run, then their median.
#include <time.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include <boost/make_shared.hpp>

#include <camera_calibration_parsers/parse.h>
#include <cv_bridge/cv_bridge.h>
#include <image_geometry/pinhole_camera_model.h>
#include <image_geometry/stereo_camera_model.h>
#include <image_proc/processor.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/PointCloud2.h>
#include <sensor_msgs/point_cloud2_iterator.h>
#include <stereo_image_proc/processor.h>
#include <stereo_msgs/DisparityImage.h>

#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "servosila_engineer/image/convert.h"
#include "servosila_engineer/ros/point_cloud_fill.h"

namespace
{
using Clock = std::chrono::steady_clock;
constexpr int kVariants = 4;  // distinct frames per camera (the rendered one plus sensor noise)
const char* const kFrame = "stereo_left_optical_frame";

double cpuNow()
{
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

double median(std::vector<double> v)
{
  if (v.empty())
    return std::numeric_limits<double>::quiet_NaN();
  std::sort(v.begin(), v.end());
  const std::size_t m = v.size() / 2;
  return v.size() % 2 ? v[m] : 0.5 * (v[m - 1] + v[m]);
}

double percentile(std::vector<double> v, double p)
{
  if (v.empty())
    return std::numeric_limits<double>::quiet_NaN();
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(std::min<double>(v.size() - 1, std::floor(p * static_cast<double>(v.size()))))];
}

// --- inputs ---------------------------------------------------------------------------------

// One camera: its calibration, its model, its raw frames, and plain OpenCV's maps.
struct Camera
{
  std::string name;
  sensor_msgs::CameraInfoPtr info;
  image_geometry::PinholeCameraModel model;
  std::vector<sensor_msgs::ImagePtr> raw;  // bayer_grbg8, kVariants of them
  cv::Mat map16a, map16b, map32x, map32y;
};

sensor_msgs::CameraInfoPtr readInfo(const std::string& file)
{
  auto info = boost::make_shared<sensor_msgs::CameraInfo>();
  std::string name;
  if (!camera_calibration_parsers::readCalibration(file, name, *info))
    throw std::runtime_error("cannot read the calibration " + file);
  info->header.frame_id = kFrame;  // both: image_geometry's StereoCameraModel asserts it
  return info;
}

sensor_msgs::ImagePtr rawMessage(const cv::Mat& bayer)
{
  auto m = boost::make_shared<sensor_msgs::Image>();
  m->header.frame_id = kFrame;
  m->width = static_cast<std::uint32_t>(bayer.cols);
  m->height = static_cast<std::uint32_t>(bayer.rows);
  m->encoding = "bayer_grbg8";
  m->step = m->width;
  m->data.assign(bayer.datastart, bayer.dataend);
  return m;
}

Camera loadCamera(const std::string& dir, const std::string& name)
{
  Camera c;
  c.name = name;
  c.info = readInfo(dir + "/" + name + ".yaml");
  c.model.fromCameraInfo(c.info);
  const cv::Mat bayer = cv::imread(dir + "/" + name + ".png", cv::IMREAD_GRAYSCALE);
  if (bayer.empty() || bayer.cols != static_cast<int>(c.info->width) || bayer.rows != static_cast<int>(c.info->height))
    throw std::runtime_error("cannot read " + dir + "/" + name + ".png at the calibration's size");
  cv::RNG rng(name == "left" ? 1 : 2);
  for (int k = 0; k < kVariants; ++k)
  {
    cv::Mat noisy = bayer.clone();
    if (k > 0)
    {
      cv::Mat noise(bayer.size(), CV_16S);
      rng.fill(noise, cv::RNG::NORMAL, 0, 2.0);
      cv::Mat sum;
      bayer.convertTo(sum, CV_16S);
      cv::add(sum, noise, sum);
      sum.convertTo(noisy, CV_8U);  // saturates
    }
    c.raw.push_back(rawMessage(noisy));
  }
  const cv::Mat K(3, 3, CV_64F, c.info->K.data()), R(3, 3, CV_64F, c.info->R.data());
  const cv::Mat P(3, 4, CV_64F, c.info->P.data());
  const cv::Mat D(1, static_cast<int>(c.info->D.size()), CV_64F, c.info->D.data());
  cv::initUndistortRectifyMap(K, D, R, P, bayer.size(), CV_16SC2, c.map16a, c.map16b);
  cv::initUndistortRectifyMap(K, D, R, P, bayer.size(), CV_32FC1, c.map32x, c.map32y);
  return c;
}

// --- the robot's path: the camera driver's conversions, then image_proc/rectify -----------

// A camera driver's output message (image_mono, image_color), buffers reused as its pool does.
struct DriverOutput
{
  sensor_msgs::ImagePtr msg = boost::make_shared<sensor_msgs::Image>();
};

// CameraDriver::publishMono / publishColor: image::toMono / image::toRgb into the message.
void driverConvert(const sensor_msgs::Image& raw, bool mono, DriverOutput* out)
{
  sensor_msgs::Image& m = *out->msg;
  const std::string e =
      mono ? servosila_engineer::image::toMono(raw.data.data(), raw.data.size(), static_cast<int>(raw.width),
                                               static_cast<int>(raw.height), raw.step, raw.encoding, &m.data)
           : servosila_engineer::image::toRgb(raw.data.data(), raw.data.size(), static_cast<int>(raw.width),
                                              static_cast<int>(raw.height), raw.step, raw.encoding, &m.data);
  if (!e.empty())
    throw std::runtime_error(e);
  m.header = raw.header;
  m.width = raw.width;
  m.height = raw.height;
  m.encoding = mono ? "mono8" : "rgb8";
  m.step = raw.width * (mono ? 1 : 3);
}

// image_proc's RectifyNodelet::imageCb: the model from camera_info (cached when it is
// unchanged), the image shared, rectifyImage, a new message with a copy of the result.
sensor_msgs::ImagePtr rectifyNodelet(const sensor_msgs::ImageConstPtr& image,
                                     const sensor_msgs::CameraInfoConstPtr& info,
                                     image_geometry::PinholeCameraModel* model, int interpolation)
{
  model->fromCameraInfo(info);
  const cv::Mat in = cv_bridge::toCvShare(image)->image;
  cv::Mat rect;
  model->rectifyImage(in, rect, interpolation);
  return cv_bridge::CvImage(image->header, image->encoding, rect).toImageMsg();
}

// --- disparity and cloud ----------------------------------------------------------------------

// launch/stereo.launch's defaults (stereo_image_proc's DisparityConfig ones, but the range),
// applied as DisparityNodelet::configure does.
void configure(stereo_image_proc::StereoProcessor* p, bool sgbm, int range, int sgbm_mode)
{
  p->setPreFilterCap(31);
  p->setCorrelationWindowSize(15);
  p->setMinDisparity(0);
  p->setDisparityRange(range);
  p->setUniquenessRatio(15.0f);
  p->setSpeckleSize(100);
  p->setSpeckleRange(4);
  if (!sgbm)
  {
    p->setStereoType(stereo_image_proc::StereoProcessor::BM);
    p->setPreFilterSize(9);
    p->setTextureThreshold(10);
    return;
  }
  p->setStereoType(stereo_image_proc::StereoProcessor::SGBM);
  p->setSgbmMode(sgbm_mode);
  p->setP1(200);
  p->setP2(400);
  p->setDisp12MaxDiff(0);
}

// What servosila_engineer/PointCloud2 does per frame (the same loops,
// ros/point_cloud_fill.h), with the new message it publishes.
void ourCloud(const stereo_msgs::DisparityImage& d, const sensor_msgs::Image& color,
              const image_geometry::StereoCameraModel& model, sensor_msgs::PointCloud2* cloud)
{
  servosila_engineer::stereo::initCloud(color.header, color.width, color.height, cloud);
  servosila_engineer::stereo::fillPoints(d, model.left(), model.left().cx() - model.right().cx(), cloud);
  servosila_engineer::stereo::fillColours(color, 3, 0, 1, 2, cloud);  // rgb8
}

// The rectified calibration at half resolution (cv::resize INTER_AREA by 2: pixel centres
// x' = (x + 0.5) / 2 - 0.5), no distortion left.
sensor_msgs::CameraInfoPtr halfInfo(const sensor_msgs::CameraInfo& full)
{
  auto h = boost::make_shared<sensor_msgs::CameraInfo>(full);
  h->width = full.width / 2;
  h->height = full.height / 2;
  std::fill(h->D.begin(), h->D.end(), 0.0);
  h->R = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  h->P[0] = full.P[0] / 2;
  h->P[2] = (full.P[2] + 0.5) / 2 - 0.5;
  h->P[3] = full.P[3] / 2;
  h->P[5] = full.P[5] / 2;
  h->P[6] = (full.P[6] + 0.5) / 2 - 0.5;
  h->K = {h->P[0], 0, h->P[2], 0, h->P[5], h->P[6], 0, 0, 1};
  return h;
}

// The rectified inputs of the stereo stage, per frame variant.
struct StereoInputs
{
  std::vector<sensor_msgs::ImagePtr> left_rect, right_rect, left_rect_color;  // full resolution
  std::vector<cv::Mat> half_left, half_right;                                 // mono8, 372x240
  image_geometry::StereoCameraModel model, half_model;
};

cv::Mat share(const sensor_msgs::ImagePtr& m)
{
  return cv_bridge::toCvShare(m)->image;
}

StereoInputs stereoInputs(Camera& left, Camera& right)
{
  StereoInputs s;
  s.model.fromCameraInfo(left.info, right.info);
  s.half_model.fromCameraInfo(halfInfo(*left.info), halfInfo(*right.info));
  for (int k = 0; k < kVariants; ++k)
  {
    DriverOutput lm, rm, lc;
    driverConvert(*left.raw[k], true, &lm);
    driverConvert(*right.raw[k], true, &rm);
    driverConvert(*left.raw[k], false, &lc);
    s.left_rect.push_back(rectifyNodelet(lm.msg, left.info, &left.model, cv::INTER_LINEAR));
    s.right_rect.push_back(rectifyNodelet(rm.msg, right.info, &right.model, cv::INTER_LINEAR));
    s.left_rect_color.push_back(rectifyNodelet(lc.msg, left.info, &left.model, cv::INTER_LINEAR));
    cv::Mat hl, hr;
    cv::resize(share(s.left_rect.back()), hl, cv::Size(), 0.5, 0.5, cv::INTER_AREA);
    cv::resize(share(s.right_rect.back()), hr, cv::Size(), 0.5, 0.5, cv::INTER_AREA);
    s.half_left.push_back(hl);
    s.half_right.push_back(hr);
  }
  return s;
}

// --- cases, runs, figures ---------------------------------------------------------------------

struct Case
{
  std::string group;   // "rectify" (per camera) or "stereo" (the pair)
  std::string camera;  // "left", "right", or "pair"
  std::string name;
  std::string what;
  std::function<void(int)> run;  // one frame (the variant index)
  int frame_divisor = 1;         // SGBM: a fifth of the frames (at least 10), to keep runs short
};

struct Stats
{
  double wall = 0, cpu = 0, wall_mean = 0, wall_min = 0, wall_p90 = 0;
};

int caseFrames(const Case& c, int frames)
{
  return c.frame_divisor > 1 ? std::max(std::min(frames, 10), frames / c.frame_divisor) : frames;
}

Stats timeCase(const Case& c, int frames)
{
  for (int i = 0; i < 3; ++i)  // warm-up: maps, buffers, the thread pool
    c.run(i % kVariants);
  std::vector<double> wall, cpu;
  frames = caseFrames(c, frames);
  for (int i = 0; i < frames; ++i)
  {
    const double c0 = cpuNow();
    const auto t0 = Clock::now();
    c.run(i % kVariants);
    wall.push_back(1e3 * std::chrono::duration<double>(Clock::now() - t0).count());
    cpu.push_back(1e3 * (cpuNow() - c0));
  }
  Stats s;
  s.wall = median(wall);
  s.cpu = median(cpu);
  double sum = 0;
  for (double w : wall)
    sum += w;
  s.wall_mean = sum / static_cast<double>(wall.size());
  s.wall_min = *std::min_element(wall.begin(), wall.end());
  s.wall_p90 = percentile(wall, 0.9);
  return s;
}

double loadAverage()
{
  double l = -1;
  std::ifstream f("/proc/loadavg");
  f >> l;
  return l;
}

// results[threads][case index][run]
using Results = std::map<int, std::vector<std::vector<Stats>>>;

Results runAll(const std::vector<Case>& cases, const std::vector<int>& thread_modes, int runs, int frames,
               std::vector<double>* loads)
{
  Results r;
  for (int t : thread_modes)
    r[t].assign(cases.size(), {});
  for (int run = 0; run < runs; ++run)
  {
    loads->push_back(loadAverage());
    for (int t : thread_modes)
    {
      cv::setNumThreads(t);
      for (std::size_t i = 0; i < cases.size(); ++i)
        r[t][i].push_back(timeCase(cases[i], frames));
    }
    std::fprintf(stderr, "stereo_bench: run %d of %d done (load %.2f)\n", run + 1, runs, loadAverage());
  }
  return r;
}

double medianOf(const std::vector<Stats>& runs, double Stats::*field)
{
  std::vector<double> v;
  for (const auto& s : runs)
    v.push_back(s.*field);
  return median(v);
}

// The median over runs of the per-run ratio a / b (wall medians).
double ratioOf(const std::vector<Stats>& a, const std::vector<Stats>& b)
{
  std::vector<double> v;
  for (std::size_t i = 0; i < a.size() && i < b.size(); ++i)
    v.push_back(a[i].wall / b[i].wall);
  return median(v);
}

// Per camera scratch, reused across frames as each path would reuse it.
struct Scratch
{
  DriverOutput mono, color;
  image_geometry::PinholeCameraModel mono_model, color_model;  // the two rectify nodelets' own
  image_proc::Processor processor;
  image_proc::ImageSet set;
  cv::Mat gray, rgb, rect, rect_color;
};

void addDriverCases(Camera& c, Scratch& s, std::vector<Case>* cases)
{
  const auto add = [&](const std::string& name, const std::string& what, std::function<void(int)> f) {
    cases->push_back(Case{"rectify", c.name, name, what, std::move(f)});
  };
  Camera* cp = &c;
  Scratch* sp = &s;
  const auto mono = [cp, sp](int k)
  {
    driverConvert(*cp->raw[k], true, &sp->mono);
    rectifyNodelet(sp->mono.msg, cp->info, &sp->mono_model, cv::INTER_LINEAR);
  };
  const auto color = [cp, sp](int k)
  {
    driverConvert(*cp->raw[k], false, &sp->color);
    rectifyNodelet(sp->color.msg, cp->info, &sp->color_model, cv::INTER_LINEAR);
  };
  add("ours_all", "driver toMono+toRgb, image_proc/rectify on both (4 outputs)",
      [mono, color](int k)
      {
        mono(k);
        color(k);
      });
  add("ours_mono", "driver toMono, rectify image_mono", mono);
  add("ours_color", "driver toRgb, rectify image_color", color);
  add("ours_debayer", "driver toMono+toRgb only",
      [cp, sp](int k)
      {
        driverConvert(*cp->raw[k], true, &sp->mono);
        driverConvert(*cp->raw[k], false, &sp->color);
      });
}

void addImageProcCases(Camera& c, Scratch& s, std::vector<Case>* cases)
{
  using P = image_proc::Processor;
  const std::vector<std::pair<std::string, int>> flags = {
      {"ip_all", P::ALL},   {"ip_rect_both", P::RECT | P::RECT_COLOR},
      {"ip_rect", P::RECT}, {"ip_rect_color", P::RECT_COLOR},
      {"ip_mono", P::MONO}, {"ip_color", P::COLOR}};
  const std::map<int, std::string> names = {{P::ALL, "mono, rect, color, rect_color"},
                                            {P::RECT | P::RECT_COLOR, "rect, rect_color"},
                                            {P::RECT, "rect alone"},
                                            {P::RECT_COLOR, "rect_color alone"},
                                            {P::MONO, "mono alone"},
                                            {P::COLOR, "color alone"}};
  for (const auto& f : flags)
  {
    const int fl = f.second;
    cases->push_back(Case{"rectify", c.name, f.first, "image_proc::Processor::process, " + names.at(fl),
                          [cp = &c, sp = &s, fl](int k)
                          {
                            if (!sp->processor.process(cp->raw[k], cp->model, sp->set, fl))
                              throw std::runtime_error("image_proc::Processor::process failed");
                          }});
  }
}

void addOpenCvCases(Camera& c, Scratch& s, std::vector<Case>* cases)
{
  for (int bits : {16, 32})
  {
    const cv::Mat* m1 = bits == 16 ? &c.map16a : &c.map32x;
    const cv::Mat* m2 = bits == 16 ? &c.map16b : &c.map32y;
    Camera* cp = &c;
    Scratch* sp = &s;
    const std::string maps = bits == 16 ? "CV_16SC2 maps" : "CV_32FC1 maps";
    const auto mono = [cp, sp, m1, m2](int k)
    {
      const cv::Mat raw(cp->info->height, cp->info->width, CV_8UC1, cp->raw[k]->data.data());
      cv::cvtColor(raw, sp->gray, cv::COLOR_BayerGB2GRAY);
      cv::remap(sp->gray, sp->rect, *m1, *m2, cv::INTER_LINEAR);
    };
    const auto color = [cp, sp, m1, m2](int k)
    {
      const cv::Mat raw(cp->info->height, cp->info->width, CV_8UC1, cp->raw[k]->data.data());
      cv::cvtColor(raw, sp->rgb, cv::COLOR_BayerGB2RGB);
      cv::remap(sp->rgb, sp->rect_color, *m1, *m2, cv::INTER_LINEAR);
    };
    const std::string p = "cv" + std::to_string(bits);
    cases->push_back(Case{"rectify", c.name, p + "_all", "cvtColor GRAY+RGB, remap both, " + maps,
                          [mono, color](int k)
                          {
                            mono(k);
                            color(k);
                          }});
    cases->push_back(Case{"rectify", c.name, p + "_mono", "cvtColor GRAY, remap, " + maps, mono});
    cases->push_back(Case{"rectify", c.name, p + "_color", "cvtColor RGB, remap, " + maps, color});
  }
}

// One disparity configuration: its own StereoProcessor, as one Disparity nodelet has.
struct Matcher
{
  std::string name, what;
  bool half = false;
  std::unique_ptr<stereo_image_proc::StereoProcessor> processor;
  std::vector<stereo_msgs::DisparityImagePtr> last;  // per variant: the cloud cases' input
};

Matcher makeMatcher(const std::string& name, const std::string& what, bool sgbm, int range, int mode, bool half)
{
  Matcher m;
  m.name = name;
  m.what = what;
  m.half = half;
  m.processor.reset(new stereo_image_proc::StereoProcessor);
  configure(m.processor.get(), sgbm, range, mode);
  m.last.resize(kVariants);
  return m;
}

std::vector<Matcher> matchers()
{
  std::vector<Matcher> v;
  v.push_back(makeMatcher("bm160", "StereoBM, range 160 (our launch default)", false, 160, 0, false));
  v.push_back(makeMatcher("bm64", "StereoBM, range 64 (stereo_image_proc's default)", false, 64, 0, false));
  v.push_back(makeMatcher("sgbm160", "StereoSGBM MODE_SGBM, range 160", true, 160, cv::StereoSGBM::MODE_SGBM, false));
  v.push_back(makeMatcher("sgbm64", "StereoSGBM MODE_SGBM, range 64", true, 64, cv::StereoSGBM::MODE_SGBM, false));
  v.push_back(makeMatcher("sgbm3way160", "StereoSGBM MODE_SGBM_3WAY, range 160 (not in DisparityConfig)", true, 160,
                          cv::StereoSGBM::MODE_SGBM_3WAY, false));
  v.push_back(
      makeMatcher("half_bm80", "resize both rect 1/2 (372x240), StereoBM range 80 (same depths)", false, 80, 0, true));
  v.push_back(makeMatcher("half_sgbm80", "resize both rect 1/2, StereoSGBM MODE_SGBM range 80", true, 80,
                          cv::StereoSGBM::MODE_SGBM, true));
  return v;
}

// Disparity for variant k (a new message each frame, as the nodelet publishes).
stereo_msgs::DisparityImagePtr disparity(Matcher& m, const StereoInputs& in, int k)
{
  auto d = boost::make_shared<stereo_msgs::DisparityImage>();
  d->header = in.left_rect[k]->header;
  if (m.half)
  {
    cv::Mat l, r;
    cv::resize(share(in.left_rect[k]), l, cv::Size(), 0.5, 0.5, cv::INTER_AREA);
    cv::resize(share(in.right_rect[k]), r, cv::Size(), 0.5, 0.5, cv::INTER_AREA);
    m.processor->processDisparity(l, r, in.half_model, *d);
  }
  else
    m.processor->processDisparity(share(in.left_rect[k]), share(in.right_rect[k]), in.model, *d);
  return d;
}

sensor_msgs::ImagePtr halfColor(const sensor_msgs::ImagePtr& full)
{
  cv::Mat h;
  cv::resize(share(full), h, cv::Size(), 0.5, 0.5, cv::INTER_AREA);
  return cv_bridge::CvImage(full->header, full->encoding, h).toImageMsg();
}

void addCloudCases(std::vector<Matcher>& ms, StereoInputs& in, std::vector<Case>* cases)
{
  Matcher& full = ms[0];  // bm160
  Matcher& half = ms[5];  // half_bm80
  const auto proc = full.processor.get();
  cases->push_back(Case{"stereo", "pair", "cloud_ours", "PointCloud2 nodelet's fill (copy), 744x480, from bm160",
                        [ip = &in, fp = &full](int k)
                        {
                          sensor_msgs::PointCloud2 cloud;
                          ourCloud(*fp->last[k], *ip->left_rect_color[k], ip->model, &cloud);
                        }});
  cases->push_back(Case{"stereo", "pair", "cloud_sip", "StereoProcessor::processPoints2, 744x480, from bm160",
                        [ip = &in, fp = &full, proc](int k)
                        {
                          sensor_msgs::PointCloud2 cloud;
                          proc->processPoints2(*fp->last[k], share(ip->left_rect_color[k]), "rgb8", ip->model, cloud);
                        }});
  cases->push_back(Case{"stereo", "pair", "half_cloud_ours", "resize left rect_color 1/2, our fill, 372x240",
                        [ip = &in, hp = &half](int k)
                        {
                          sensor_msgs::PointCloud2 cloud;
                          ourCloud(*hp->last[k], *halfColor(ip->left_rect_color[k]), ip->half_model, &cloud);
                        }});
}

void addStereoCases(std::vector<Matcher>& ms, StereoInputs& in, std::vector<Case>* cases)
{
  for (auto& m : ms)
  {
    for (int k = 0; k < kVariants; ++k)
      m.last[k] = disparity(m, in, k);
    Matcher* mp = &m;
    const int divisor = m.name.find("sgbm") != std::string::npos ? 5 : 1;
    cases->push_back(Case{"stereo", "pair", m.name, "processDisparity: " + m.what,
                          [mp, ip = &in](int k) { disparity(*mp, *ip, k); }, divisor});
  }
  addCloudCases(ms, in, cases);
}

// stereo_image_proc's own all-in-one: StereoProcessor::process from the raw pair.
struct WholeSip
{
  stereo_image_proc::StereoProcessor processor;
  stereo_image_proc::StereoImageSet set;
};

void addWholeCase(WholeSip& w, Camera& l, Camera& r, StereoInputs& in, std::vector<Case>* cases)
{
  configure(&w.processor, false, 160, 0);
  using S = stereo_image_proc::StereoProcessor;
  constexpr int flags = S::LEFT_RECT | S::LEFT_RECT_COLOR | S::RIGHT_RECT | S::DISPARITY | S::POINT_CLOUD2;
  cases->push_back(Case{"stereo", "pair", "sip_process_bm160",
                        "StereoProcessor::process: raw pair -> rects, BM 160 disparity, points2",
                        [wp = &w, lp = &l, rp = &r, ip = &in](int k)
                        {
                          if (!wp->processor.process(lp->raw[k], rp->raw[k], ip->model, wp->set, flags))
                            throw std::runtime_error("StereoProcessor::process failed");
                        }});
}

// --- correctness checks and disparity quality (variant 0) ---------------------------------------

double maxDiff(const cv::Mat& a, const cv::Mat& b)
{
  if (a.size() != b.size() || a.type() != b.type())
    return std::numeric_limits<double>::infinity();
  return cv::norm(a, b, cv::NORM_INF);
}

std::map<std::string, double> checks(Camera& c, Scratch& s)
{
  std::map<std::string, double> out;
  cv::Mat rect_geometry, rect16, rect32;
  driverConvert(*c.raw[0], true, &s.mono);
  c.model.rectifyImage(share(s.mono.msg), rect_geometry, cv::INTER_LINEAR);
  cv::remap(share(s.mono.msg), rect16, c.map16a, c.map16b, cv::INTER_LINEAR);
  cv::remap(share(s.mono.msg), rect32, c.map32x, c.map32y, cv::INTER_LINEAR);
  out["rectifyImage_vs_remap16_maxdiff"] = maxDiff(rect_geometry, rect16);
  out["rectifyImage_vs_remap32_maxdiff"] = maxDiff(rect_geometry, rect32);
  image_proc::ImageSet set;
  s.processor.process(c.raw[0], c.model, set, image_proc::Processor::ALL);
  out["ours_mono_vs_image_proc_mono_maxdiff"] = maxDiff(share(s.mono.msg), set.mono);
  driverConvert(*c.raw[0], false, &s.color);
  cv::Mat bgr;
  cv::cvtColor(share(s.color.msg), bgr, cv::COLOR_RGB2BGR);
  out["ours_color_vs_image_proc_color_maxdiff"] = set.color_encoding == "bgr8" ? maxDiff(bgr, set.color) : -1;
  return out;
}

// The true depth (left_depth.png, mm, raw left pixels) in the rectified left image.
cv::Mat trueDepth(const std::string& dir, const Camera& left)
{
  const cv::Mat mm = cv::imread(dir + "/left_depth.png", cv::IMREAD_ANYDEPTH);
  if (mm.empty())
    return cv::Mat();
  cv::Mat m;
  mm.convertTo(m, CV_32F, 1e-3);
  cv::Mat rect;
  cv::remap(m, rect, left.map32x, left.map32y, cv::INTER_NEAREST);
  return rect;
}

struct Quality
{
  double valid = 0, good = 0;  // % of pixels with a true depth: with a disparity; within 5 % of the truth
};

Quality quality(const stereo_msgs::DisparityImage& d, const cv::Mat& truth_full)
{
  Quality q;
  if (truth_full.empty())
    return q;
  cv::Mat truth = truth_full;
  if (static_cast<int>(d.image.width) != truth.cols)
    cv::resize(truth_full, truth, cv::Size(static_cast<int>(d.image.width), static_cast<int>(d.image.height)), 0, 0,
               cv::INTER_NEAREST);
  const cv::Mat disp(d.image.height, d.image.width, CV_32F, const_cast<std::uint8_t*>(d.image.data.data()));
  long with_truth = 0, valid = 0, good = 0;
  for (int v = 0; v < disp.rows; ++v)
    for (int u = 0; u < disp.cols; ++u)
    {
      const float zt = truth.at<float>(v, u), dv = disp.at<float>(v, u);
      if (!(zt > 0))
        continue;
      ++with_truth;
      if (!(dv >= d.min_disparity && dv <= d.max_disparity && dv > 0))
        continue;
      ++valid;
      if (std::fabs(d.f * d.T / dv - zt) < 0.05f * zt)
        ++good;
    }
  q.valid = with_truth ? 100.0 * valid / with_truth : 0;
  q.good = with_truth ? 100.0 * good / with_truth : 0;
  return q;
}

// --- the tables ----------------------------------------------------------------------------------

struct Bench
{
  std::vector<Case> cases;
  Results results;
  std::vector<int> threads;
  int default_threads = 0;

  int index(const std::string& camera, const std::string& name) const
  {
    for (std::size_t i = 0; i < cases.size(); ++i)
      if (cases[i].camera == camera && cases[i].name == name)
        return static_cast<int>(i);
    throw std::logic_error("no case " + camera + "/" + name);
  }
  const std::vector<Stats>& of(int t, const std::string& camera, const std::string& name) const
  {
    return results.at(t)[static_cast<std::size_t>(index(camera, name))];
  }
};

std::string threadLabel(const Bench& b, int t)
{
  return t == 1 ? "1 thread" : "default (" + std::to_string(b.default_threads) + " threads)";
}

void printRectify(const Bench& b)
{
  for (int t : b.threads)
  {
    std::printf("\n== debayer + rectify, per camera and frame, 744x480 bayer_grbg8; OpenCV %s\n",
                threadLabel(b, t).c_str());
    std::printf("   %-14s %8s %8s %8s %8s %7s  %s\n", "case", "left ms", "right ms", "left cpu", "p90 ms", "x ours",
                "what");
    for (const auto& c : b.cases)
    {
      if (c.camera != "left")
        continue;
      const auto& l = b.of(t, "left", c.name);
      const auto& r = b.of(t, "right", c.name);
      std::printf("   %-14s %8.2f %8.2f %8.2f %8.2f %7.2f  %s\n", c.name.c_str(), medianOf(l, &Stats::wall),
                  medianOf(r, &Stats::wall), medianOf(l, &Stats::cpu), medianOf(l, &Stats::wall_p90),
                  ratioOf(l, b.of(t, "left", "ours_all")), c.what.c_str());
    }
  }
}

void printStereo(const Bench& b, const std::map<std::string, Quality>& q)
{
  for (int t : b.threads)
  {
    std::printf("\n== disparity and cloud, the pair, per frame; OpenCV %s\n", threadLabel(b, t).c_str());
    std::printf("   %-18s %8s %8s %8s %7s %7s %7s  %s\n", "case", "wall ms", "cpu ms", "p90 ms", "x bm160", "valid%",
                "good%", "what");
    for (const auto& c : b.cases)
    {
      if (c.group != "stereo")
        continue;
      const auto& s = b.of(t, "pair", c.name);
      const auto it = q.find(c.name);
      std::printf("   %-18s %8.2f %8.2f %8.2f %7.2f ", c.name.c_str(), medianOf(s, &Stats::wall),
                  medianOf(s, &Stats::cpu), medianOf(s, &Stats::wall_p90), ratioOf(s, b.of(t, "pair", "bm160")));
      if (it != q.end())
        std::printf("%7.1f %7.1f  %s\n", it->second.valid, it->second.good, c.what.c_str());
      else
        std::printf("%7s %7s  %s\n", "", "", c.what.c_str());
    }
  }
}

// A whole pair's frame: parts summed within each run.
struct Pipeline
{
  std::string name, what;
  std::vector<std::pair<std::string, std::string>> parts;  // (camera, case)
};

std::vector<Pipeline> pipelines()
{
  const std::vector<std::pair<std::string, std::string>> ours = {
      {"left", "ours_mono"}, {"right", "ours_mono"}, {"left", "ours_color"}};
  const std::vector<std::pair<std::string, std::string>> cv16 = {
      {"left", "cv16_mono"}, {"right", "cv16_mono"}, {"left", "cv16_color"}};
  std::vector<Pipeline> v;
  for (const char* m : {"bm160", "bm64", "sgbm160", "sgbm64", "sgbm3way160", "half_bm80", "half_sgbm80"})
  {
    const std::string name(m);
    const std::string cloud = name.rfind("half_", 0) == 0 ? "half_cloud_ours" : "cloud_ours";
    std::string what = "our front end (mono both, colour left), ";
    what.append(name).append(", ").append(cloud);
    Pipeline p{"ours+" + name, what, ours};
    p.parts.push_back({"pair", name});
    p.parts.push_back({"pair", cloud});
    v.push_back(p);
    if (name == "bm160" || name == "bm64" || name == "half_bm80")
    {
      std::string cv_what = "plain OpenCV front end (16SC2), ";
      cv_what.append(name).append(", ").append(cloud);
      Pipeline q{"cv16+" + name, cv_what, cv16};
      q.parts.push_back({"pair", name});
      q.parts.push_back({"pair", cloud});
      v.push_back(q);
    }
  }
  v.push_back(Pipeline{"sip_process_bm160",
                       "StereoProcessor::process (its own front end), BM 160, points2",
                       {{"pair", "sip_process_bm160"}}});
  return v;
}

struct PipelineFigures
{
  double wall = 0, cpu = 0;
  std::vector<double> wall_runs, cpu_runs;
};

PipelineFigures figures(const Bench& b, int t, const Pipeline& p)
{
  PipelineFigures f;
  const std::size_t runs = b.of(t, "pair", "bm160").size();
  for (std::size_t r = 0; r < runs; ++r)
  {
    double w = 0, c = 0;
    for (const auto& part : p.parts)
    {
      w += b.of(t, part.first, part.second)[r].wall;
      c += b.of(t, part.first, part.second)[r].cpu;
    }
    f.wall_runs.push_back(w);
    f.cpu_runs.push_back(c);
  }
  f.wall = median(f.wall_runs);
  f.cpu = median(f.cpu_runs);
  return f;
}

void printPipelines(const Bench& b)
{
  std::printf("\n== the stereo pair per frame: debayer+rectify (mono both sides, colour left) + disparity + cloud\n");
  std::printf(
      "   (sums of the parts within each run, then medians; target: 15 fps within one core = 66.7 ms of CPU)\n");
  for (int t : b.threads)
  {
    std::printf("   OpenCV %s\n", threadLabel(b, t).c_str());
    std::printf("     %-20s %8s %8s %8s %12s %s\n", "pipeline", "wall ms", "fps", "cpu ms", "fps per core",
                "15 fps/core?");
    for (const auto& p : pipelines())
    {
      const PipelineFigures f = figures(b, t, p);
      std::printf("     %-20s %8.1f %8.1f %8.1f %12.1f %s\n", p.name.c_str(), f.wall, 1e3 / f.wall, f.cpu, 1e3 / f.cpu,
                  1e3 / f.cpu >= 15.0 ? "yes" : "no");
    }
  }
}

// --- JSON -------------------------------------------------------------------------------------------

std::string jsonString(const std::string& s)
{
  std::string o = "\"";
  for (char ch : s)
  {
    if (ch == '"' || ch == '\\')
      o += '\\';
    o += ch;
  }
  return o + "\"";
}

std::string jsonNumber(double x)
{
  if (!std::isfinite(x))
    return "null";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.4f", x);
  return buf;
}

void writeCaseJson(std::ofstream& f, const Bench& b, std::size_t i, int frames)
{
  const Case& c = b.cases[i];
  f << "    {\"group\": " << jsonString(c.group) << ", \"camera\": " << jsonString(c.camera)
    << ", \"name\": " << jsonString(c.name) << ", \"what\": " << jsonString(c.what)
    << ", \"frames_per_run\": " << caseFrames(c, frames) << ", \"threads\": {";
  bool first_t = true;
  for (int t : b.threads)
  {
    const auto& runs = b.results.at(t)[i];
    f << (first_t ? "" : ", ") << "\"" << t << "\": {\"wall_ms\": " << jsonNumber(medianOf(runs, &Stats::wall))
      << ", \"cpu_ms\": " << jsonNumber(medianOf(runs, &Stats::cpu)) << ", \"runs\": [";
    for (std::size_t r = 0; r < runs.size(); ++r)
      f << (r ? ", " : "") << "{\"wall_median_ms\": " << jsonNumber(runs[r].wall)
        << ", \"cpu_median_ms\": " << jsonNumber(runs[r].cpu) << ", \"wall_mean_ms\": " << jsonNumber(runs[r].wall_mean)
        << ", \"wall_min_ms\": " << jsonNumber(runs[r].wall_min)
        << ", \"wall_p90_ms\": " << jsonNumber(runs[r].wall_p90) << "}";
    f << "]}";
    first_t = false;
  }
  f << "}}" << (i + 1 < b.cases.size() ? "," : "") << "\n";
}

void writePipelinesJson(std::ofstream& f, const Bench& b)
{
  const auto ps = pipelines();
  f << "  \"pipelines\": [\n";
  for (std::size_t i = 0; i < ps.size(); ++i)
  {
    f << "    {\"name\": " << jsonString(ps[i].name) << ", \"what\": " << jsonString(ps[i].what) << ", \"threads\": {";
    bool first = true;
    for (int t : b.threads)
    {
      const PipelineFigures p = figures(b, t, ps[i]);
      f << (first ? "" : ", ") << "\"" << t << "\": {\"wall_ms\": " << jsonNumber(p.wall)
        << ", \"cpu_ms\": " << jsonNumber(p.cpu) << ", \"fps\": " << jsonNumber(1e3 / p.wall)
        << ", \"fps_per_core\": " << jsonNumber(1e3 / p.cpu) << "}";
      first = false;
    }
    f << "}}" << (i + 1 < ps.size() ? "," : "") << "\n";
  }
  f << "  ],\n";
}

struct Meta
{
  int runs = 0, frames = 0;
  std::vector<double> loads;
  std::map<std::string, std::map<std::string, double>> checks;
  std::map<std::string, Quality> quality;
  bool pipelines = false;  // both the rectify and the stereo cases ran
};

void writeJson(const std::string& path, const Bench& b, const Meta& m)
{
  std::ofstream f(path);
  f << "{\n  \"opencv\": " << jsonString(CV_VERSION) << ", \"default_threads\": " << b.default_threads
    << ", \"runs\": " << m.runs << ", \"frames_per_run\": " << m.frames << ",\n  \"load1_per_run\": [";
  for (std::size_t i = 0; i < m.loads.size(); ++i)
    f << (i ? ", " : "") << jsonNumber(m.loads[i]);
  f << "],\n  \"checks\": {";
  bool first = true;
  for (const auto& cam : m.checks)
    for (const auto& kv : cam.second)
    {
      f << (first ? "" : ", ") << jsonString(cam.first + "." + kv.first) << ": " << jsonNumber(kv.second);
      first = false;
    }
  f << "},\n  \"quality\": {";
  first = true;
  for (const auto& q : m.quality)
  {
    f << (first ? "" : ", ") << jsonString(q.first) << ": {\"valid_pct\": " << jsonNumber(q.second.valid)
      << ", \"within5pct_pct\": " << jsonNumber(q.second.good) << "}";
    first = false;
  }
  f << "},\n";
  if (m.pipelines)
    writePipelinesJson(f, b);
  f << "  \"cases\": [\n";
  for (std::size_t i = 0; i < b.cases.size(); ++i)
    writeCaseJson(f, b, i, m.frames);
  f << "  ]\n}\n";
}

// --- main -------------------------------------------------------------------------------------------

std::string buildInfo(const std::string& key)
{
  const std::string& info = cv::getBuildInformation();
  const std::size_t at = info.find(key);
  if (at == std::string::npos)
    return "?";
  std::size_t from = info.find_first_not_of(" :", at + key.size());
  const std::size_t to = info.find('\n', from);
  return info.substr(from, to - from);
}

struct Options
{
  std::string dir, json, threads = "both", only = "all";
  int runs = 5, frames = 100;
};

Options parse(int argc, char** argv)
{
  Options o;
  for (int i = 1; i + 1 < argc; i += 2)
  {
    const std::string k = argv[i], v = argv[i + 1];
    if (k == "--dir")
      o.dir = v;
    else if (k == "--json")
      o.json = v;
    else if (k == "--threads")
      o.threads = v;
    else if (k == "--only")
      o.only = v;
    else if (k == "--runs")
      o.runs = std::stoi(v);
    else if (k == "--frames")
      o.frames = std::stoi(v);
    else
      throw std::runtime_error("unknown option " + k);
  }
  if (o.dir.empty() || o.runs < 1 || o.frames < 1 ||
      (o.threads != "both" && o.threads != "default" && o.threads != "1") ||
      (o.only != "all" && o.only != "rectify" && o.only != "stereo"))
    throw std::runtime_error(
        "usage: stereo_bench --dir DIR [--runs 5] [--frames 100] [--json FILE] [--threads both|default|1] "
        "[--only all|rectify|stereo]");
  return o;
}

void printChecks(const Meta& m)
{
  std::printf("\nchecks (frame 0; max abs difference, grey levels):\n");
  for (const auto& cam : m.checks)
    for (const auto& kv : cam.second)
      std::printf("   %-6s %-42s %g\n", cam.first.c_str(), kv.first.c_str(), kv.second);
}

// Everything the cases refer to, alive for the whole run.
struct World
{
  Camera left, right;
  Scratch left_scratch, right_scratch;
  StereoInputs stereo;
  std::vector<Matcher> matchers;
  WholeSip whole;
};

void buildCases(World& w, const Options& o, const cv::Mat& truth, Bench* b, Meta* m)
{
  if (o.only != "stereo")
    for (const auto& cs : {std::make_pair(&w.left, &w.left_scratch), std::make_pair(&w.right, &w.right_scratch)})
    {
      addDriverCases(*cs.first, *cs.second, &b->cases);
      addImageProcCases(*cs.first, *cs.second, &b->cases);
      addOpenCvCases(*cs.first, *cs.second, &b->cases);
      m->checks[cs.first->name] = checks(*cs.first, *cs.second);
    }
  if (o.only != "rectify")
  {
    w.matchers = matchers();
    addStereoCases(w.matchers, w.stereo, &b->cases);
    for (const auto& mt : w.matchers)
      m->quality[mt.name] = quality(*mt.last[0], truth);
    addWholeCase(w.whole, w.left, w.right, w.stereo, &b->cases);
  }
}

int run(const Options& o)
{
  Bench b;
  b.default_threads = cv::getNumThreads();
  if (o.threads != "1")
    b.threads.push_back(b.default_threads);
  if (o.threads != "default")
    b.threads.push_back(1);
  World w;
  w.left = loadCamera(o.dir, "left");
  w.right = loadCamera(o.dir, "right");
  w.stereo = stereoInputs(w.left, w.right);
  Meta m;
  m.runs = o.runs;
  m.frames = o.frames;
  m.pipelines = o.only == "all";
  buildCases(w, o, trueDepth(o.dir, w.left), &b, &m);
  std::printf(
      "OpenCV %s, parallel framework: %s, default threads %d; %d runs x %d frames per case (%d variants "
      "cycled), cases interleaved; load average at start %.2f\n",
      CV_VERSION, buildInfo("Parallel framework").c_str(), b.default_threads, o.runs, o.frames, kVariants,
      loadAverage());
  b.results = runAll(b.cases, b.threads, o.runs, o.frames, &m.loads);
  cv::setNumThreads(b.default_threads);
  if (o.only != "stereo")
    printRectify(b);
  if (o.only != "rectify")
  {
    printStereo(b, m.quality);
    if (o.only == "all")
      printPipelines(b);
  }
  if (o.only != "stereo")
    printChecks(m);
  std::printf("\nload average at the end: %.2f (per run: ", loadAverage());
  for (double l : m.loads)
    std::printf("%.2f ", l);
  std::printf(")\n");
  if (!o.json.empty())
  {
    writeJson(o.json, b, m);
    std::printf("raw figures: %s\n", o.json.c_str());
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv)
{
  try
  {
    return run(parse(argc, argv));
  }
  catch (const std::exception& e)
  {
    std::fprintf(stderr, "stereo_bench: %s\n", e.what());
    return 1;
  }
}
