// rig_render: the rendered camera rig (issue 21) from the command line, ROS-free. Writes
// images as the robot's cameras give them (Bayer GRBG, 8-bit PNG), optionally RGB, and
// the truth: each camera's camera_info YAML (camera_calibration_parsers' format), the
// board poses (views.json) or the room's geometry (room.json) and depth (.npy, metres).
//   rig_render boards --out DIR [--camera lab|left|right|wide|stereo] [--views N] [--seed N]
//                     [--board 8x6] [--square 0.06] [--border 0.03] [--supersample 3] [--noise SIGMA] [--rgb]
//   rig_render room   --out DIR [--seed N] [--supersample 3] [--noise SIGMA]
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <sys/stat.h>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "servosila_engineer/rig/rig_camera.h"
#include "servosila_engineer/rig/rig_renderer.h"
#include "servosila_engineer/rig/rig_scene.h"

using namespace servosila_engineer::rig;

namespace
{
int usage(const std::string& why)
{
  if (!why.empty())
    std::fprintf(stderr, "rig_render: %s\n", why.c_str());
  std::fprintf(stderr,
               "usage:\n"
               "  rig_render boards --out DIR [--camera lab|left|right|wide|stereo] [--views N] [--seed N]\n"
               "                    [--board 8x6] [--square 0.06] [--border 0.03] [--supersample 3]\n"
               "                    [--noise SIGMA] [--rgb]\n"
               "  rig_render room   --out DIR [--seed N] [--supersample 3] [--noise SIGMA]\n"
               "boards: N checkerboard views spread over the image: DIR/<camera>_NNN.png (Bayer GRBG),\n"
               "  with --rgb DIR/<camera>_NNN_rgb.png; DIR/<camera>.yaml (the true camera_info),\n"
               "  DIR/views.json (board, and each view's board-to-camera rvec/tvec and true corners).\n"
               "  Cameras: lab = left = the lab pair's left camera, right, wide (equidistant), stereo.\n"
               "room: the textured room seen by the lab pair: DIR/{left,right}.png (Bayer GRBG),\n"
               "  {left,right}_rgb.png, {left,right}_depth.npy (float32 z, metres; 0 = nothing),\n"
               "  {left,right}_depth.png (uint16 millimetres), {left,right}.yaml, room.json.\n"
               "noise: Gaussian sensor noise (grey levels, seeded) added before the mosaic.\n");
  return 2;
}

struct Args
{
  std::map<std::string, std::string> values;
  std::map<std::string, bool> flags;
  std::string error;
  std::string get(const std::string& k, const std::string& d = "") const
  {
    auto it = values.find(k);
    return it == values.end() ? d : it->second;
  }
  double number(const std::string& k, double d)
  {
    const std::string s = get(k);
    if (s.empty())
      return d;
    char* end = nullptr;
    const double v = std::strtod(s.c_str(), &end);
    if (end == s.c_str() || *end != '\0')
      error = "--" + k + " wants a number, not \"" + s + "\"";
    return v;
  }
};

Args parse(int argc, char** argv, int first)
{
  Args a;
  for (int i = first; i < argc; ++i)
  {
    const std::string k = argv[i];
    if (k.rfind("--", 0) != 0)
    {
      a.error = "unexpected argument \"" + k + "\"";
      break;
    }
    if (k == "--rgb")
      a.flags[k.substr(2)] = true;
    else if (i + 1 < argc)
      a.values[k.substr(2)] = argv[++i];
    else
      a.error = k + " wants a value";
  }
  return a;
}

std::string writeNpy(const cv::Mat& m, const std::string& path)
{
  std::ostringstream header;
  header << "{'descr': '<f4', 'fortran_order': False, 'shape': (" << m.rows << ", " << m.cols << "), }";
  std::string h = header.str();
  while ((10 + h.size() + 1) % 64 != 0)
    h += ' ';
  h += '\n';
  std::ofstream f(path, std::ios::binary);
  const char magic[] = {'\x93', 'N', 'U', 'M', 'P', 'Y', 1, 0};
  f.write(magic, sizeof magic);
  const std::uint16_t len = static_cast<std::uint16_t>(h.size());
  f.put(static_cast<char>(len & 0xff));
  f.put(static_cast<char>(len >> 8));
  f << h;
  for (int r = 0; r < m.rows; ++r)
    f.write(reinterpret_cast<const char*>(m.ptr<float>(r)), static_cast<std::streamsize>(m.cols * sizeof(float)));
  f.close();
  return f ? std::string() : "cannot write " + path;
}

// Writes the view's Bayer mosaic (and RGB if asked) as PNGs, noise added first.
std::string writeImages(const RenderedView& view, const std::string& stem, double noise, unsigned seed, bool rgb)
{
  cv::Mat img = view.rgb;
  if (noise > 0)
  {
    cv::Mat n(img.size(), CV_32FC3), f;
    cv::RNG rng(0x7015e + seed);
    rng.fill(n, cv::RNG::NORMAL, 0.0, noise);
    img.convertTo(f, CV_32FC3);
    f += n;
    f.convertTo(img, CV_8UC3);
  }
  if (!cv::imwrite(stem + ".png", toBayerGrbg(img)))
    return "cannot write " + stem + ".png";
  cv::Mat bgr;
  cv::cvtColor(img, bgr, cv::COLOR_RGB2BGR);
  if (rgb && !cv::imwrite(stem + "_rgb.png", bgr))
    return "cannot write " + stem + "_rgb.png";
  return std::string();
}

std::string json(const cv::Vec3d& v)
{
  char buf[120];
  std::snprintf(buf, sizeof buf, "[%.12g, %.12g, %.12g]", v[0], v[1], v[2]);
  return buf;
}

struct NamedCamera
{
  std::string name;
  RigCamera camera;
  CameraInfo info;
};

// The cameras a --camera name stands for, placed in the rig (the first camera's frame).
std::string camerasFor(const std::string& which, std::vector<NamedCamera>* out)
{
  const StereoRig lab = labStereoRig();
  CameraInfo l, r;
  std::string e = stereoTruth(lab, &l, &r);
  if (!e.empty())
    return e;
  if (which == "lab" || which == "left")
    out->push_back({"left", {lab.left, Pose()}, monoCameraInfo(lab.left, "left")});
  else if (which == "right")
    out->push_back({"right", {lab.right, Pose()}, monoCameraInfo(lab.right, "right")});
  else if (which == "wide")
    out->push_back({"wide", {wideAngleCamera(), Pose()}, monoCameraInfo(wideAngleCamera(), "wide")});
  else if (which == "stereo")
  {
    out->push_back({"left", {lab.left, Pose()}, l});
    out->push_back({"right", {lab.right, lab.right_to_left}, r});
  }
  else
    return "unknown --camera \"" + which + "\" (lab, left, right, wide or stereo)";
  return std::string();
}

std::string viewJson(const BoardSpec& board, const std::vector<NamedCamera>& cams, const Pose& board_to_rig)
{
  std::ostringstream os;
  os << "    {";
  for (std::size_t c = 0; c < cams.size(); ++c)
  {
    const Pose p = cams[c].camera.pose.inverse() * board_to_rig;
    std::vector<cv::Point3d> pts;
    for (const auto& q : boardCorners(board))
    {
      const cv::Vec3d v = p.apply(cv::Vec3d(q.x, q.y, q.z));
      pts.emplace_back(v[0], v[1], v[2]);
    }
    std::vector<cv::Point2d> px;
    projectPoints(cams[c].camera.model, pts, &px);
    os << (c ? ", " : "") << "\"" << cams[c].name << "\": {\"rvec\": " << json(p.rvec()) << ", \"tvec\": " << json(p.t)
       << ", \"corners\": [";
    char buf[64];
    for (std::size_t k = 0; k < px.size(); ++k)
    {
      std::snprintf(buf, sizeof buf, "%s[%.6f, %.6f]", k ? ", " : "", px[k].x, px[k].y);
      os << buf;
    }
    os << "]}";
  }
  os << "}";
  return os.str();
}

bool parseBoard(const std::string& s, BoardSpec* board)
{
  return std::sscanf(s.c_str(), "%dx%d", &board->cols, &board->rows) == 2;
}

int boards(Args& a)
{
  const std::string out = a.get("out");
  BoardSpec board;
  if (!parseBoard(a.get("board", "8x6"), &board))
    return usage("--board wants COLSxROWS inner corners, e.g. 8x6");
  board.square = a.number("square", 0.06);
  board.border = a.number("border", 0.03);
  const int n = static_cast<int>(a.number("views", 20));
  const unsigned seed = static_cast<unsigned>(a.number("seed", 1));
  const double noise = a.number("noise", 0.0);
  RenderOptions options;
  options.supersample = static_cast<int>(a.number("supersample", 3));
  if (!a.error.empty() || out.empty())
    return usage(out.empty() ? "boards wants --out DIR" : a.error);
  std::vector<NamedCamera> cams;
  std::string e = camerasFor(a.get("camera", "lab"), &cams);
  std::vector<RigCamera> rig;
  for (const auto& c : cams)
    rig.push_back(c.camera);
  std::vector<Pose> poses;
  if (e.empty())
    e = boardViews(board, rig, n, seed, &poses);
  for (std::size_t c = 0; c < cams.size() && e.empty(); ++c)
    e = writeCameraInfoYaml(cams[c].info, out + "/" + cams[c].name + ".yaml");
  if (!e.empty())
    return std::fprintf(stderr, "rig_render: %s\n", e.c_str()), 1;
  RigRenderer renderer(options);
  const auto t0 = std::chrono::steady_clock::now();
  std::ostringstream views;
  for (int i = 0; i < n; ++i)
  {
    for (std::size_t c = 0; c < cams.size(); ++c)
    {
      RenderedView view;
      const Scene scene = makeBoardScene(board, cams[c].camera.pose.inverse() * poses[i]);
      e = renderer.render(scene, cams[c].camera.model, Pose(), &view);
      char stem[32];
      std::snprintf(stem, sizeof stem, "/%s_%03d", cams[c].name.c_str(), i);
      if (e.empty())
        e = writeImages(view, out + stem, noise, static_cast<unsigned>(seed * 100003u + i * 7u + c), a.flags["rgb"]);
      if (!e.empty())
        return std::fprintf(stderr, "rig_render: view %d: %s\n", i, e.c_str()), 1;
    }
    views << (i ? ",\n" : "") << viewJson(board, cams, poses[i]);
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if ((i + 1) % 5 == 0 || i + 1 == n)
      std::printf("rig_render: %d/%d views (%.1f s)\n", i + 1, n, s), std::fflush(stdout);
  }
  std::ofstream f(out + "/views.json");
  f << "{\"board\": {\"cols\": " << board.cols << ", \"rows\": " << board.rows << ", \"square\": " << board.square
    << ", \"border\": " << board.border << "},\n \"cameras\": [";
  for (std::size_t c = 0; c < cams.size(); ++c)
    f << (c ? ", " : "") << "\"" << cams[c].name << "\"";
  f << "],\n \"views\": [\n" << views.str() << "\n ]}\n";
  f.close();
  return f ? 0 : (std::fprintf(stderr, "rig_render: cannot write %s/views.json\n", out.c_str()), 1);
}

std::string roomJson(const RoomTruth& t, const StereoRig& lab)
{
  std::ostringstream os;
  const Pose w2l = t.left_camera.inverse();
  os << "{\"near_face_z\": " << t.near_face_z << ", \"far_face_z\": " << t.far_face_z << ",\n \"near_face_xy\": ["
     << t.near_face_xy[0] << ", " << t.near_face_xy[1] << ", " << t.near_face_xy[2] << ", " << t.near_face_xy[3]
     << "],\n \"far_face_xy\": [" << t.far_face_xy[0] << ", " << t.far_face_xy[1] << ", " << t.far_face_xy[2] << ", "
     << t.far_face_xy[3] << "],\n \"table_top_y\": " << t.table_top_y << ",\n \"table_top_xz\": [" << t.table_top_xz[0]
     << ", " << t.table_top_xz[1] << ", " << t.table_top_xz[2] << ", " << t.table_top_xz[3]
     << "],\n \"left_camera_to_world\": {\"rvec\": " << json(t.left_camera.rvec())
     << ", \"t\": " << json(t.left_camera.t) << "},\n \"right_to_left\": {\"rvec\": " << json(lab.right_to_left.rvec())
     << ", \"t\": " << json(lab.right_to_left.t) << "},\n \"lines_in_left_camera\": [";
  for (std::size_t i = 0; i < t.lines.size(); ++i)
    os << (i ? ",\n   " : "\n   ") << "[" << json(w2l.apply(t.lines[i].first)) << ", "
       << json(w2l.apply(t.lines[i].second)) << "]";
  os << "]}\n";
  return os.str();
}

int room(Args& a)
{
  const std::string out = a.get("out");
  const unsigned seed = static_cast<unsigned>(a.number("seed", 1));
  const double noise = a.number("noise", 0.0);
  RenderOptions options;
  options.supersample = static_cast<int>(a.number("supersample", 3));
  if (!a.error.empty() || out.empty())
    return usage(out.empty() ? "room wants --out DIR" : a.error);
  RoomTruth truth;
  const Scene scene = makeRoomScene(seed, &truth);
  const StereoRig lab = labStereoRig();
  CameraInfo infos[2];
  std::string e = stereoTruth(lab, &infos[0], &infos[1]);
  RigRenderer renderer(options);
  const char* names[2] = {"left", "right"};
  const CameraModel models[2] = {lab.left, lab.right};
  const Pose poses[2] = {truth.left_camera, truth.left_camera * lab.right_to_left};
  for (int c = 0; c < 2 && e.empty(); ++c)
  {
    RenderedView view;
    const std::string stem = out + "/" + names[c];
    e = renderer.render(scene, models[c], poses[c], &view);
    if (e.empty())
      e = writeImages(view, stem, noise, seed * 31u + c, true);
    if (e.empty())
      e = writeNpy(view.depth, stem + "_depth.npy");
    cv::Mat mm;
    view.depth.convertTo(mm, CV_16UC1, 1000.0);
    if (e.empty() && !cv::imwrite(stem + "_depth.png", mm))
      e = "cannot write " + stem + "_depth.png";
    if (e.empty())
      e = writeCameraInfoYaml(infos[c], stem + ".yaml");
    std::printf("rig_render: room, %s camera\n", names[c]);
  }
  std::ofstream f(out + "/room.json");
  f << roomJson(truth, lab);
  f.close();
  if (e.empty() && !f)
    e = "cannot write " + out + "/room.json";
  return e.empty() ? 0 : (std::fprintf(stderr, "rig_render: %s\n", e.c_str()), 1);
}
}  // namespace

int main(int argc, char** argv)
{
  if (argc < 2)
    return usage("");
  const std::string cmd = argv[1];
  Args a = parse(argc, argv, 2);
  if (!a.error.empty())
    return usage(a.error);
  const std::string out = a.get("out");
  for (std::size_t i = 1; i <= out.size(); ++i)  // mkdir -p
    if (i == out.size() || out[i] == '/')
      ::mkdir(out.substr(0, i).c_str(), 0755);
  if (cmd == "boards")
    return boards(a);
  if (cmd == "room")
    return room(a);
  return usage(cmd == "-h" || cmd == "--help" ? "" : "unknown command \"" + cmd + "\"");
}
