// The benchmark's baseline: a camera publisher written the way OpenCV-based ROS 1
// drivers work (video_stream_opencv and the like): cv::VideoCapture with the V4L2
// backend in a grabbing thread that always runs, a publishing loop at fps, cv_bridge
// for the message, and the header stamped at publish time. Not part of the product.
//
// Parameters: ~device, ~width, ~height, ~fps, ~pixel_format (FourCC), ~frame_id,
// ~convert_rgb (true: OpenCV converts to bgr8, as those drivers publish; false: the
// raw bytes, with the encoding of the FourCC, so a checker can read test frames).
#include <ros/ros.h>

#include <atomic>
#include <mutex>
#include <thread>

#include <cv_bridge/cv_bridge.h>
#include <image_transport/image_transport.h>
#include <opencv2/core.hpp>
#include <opencv2/videoio.hpp>

#include "servosila_engineer/camera/pixel_format.h"

namespace
{
// cap opened on the V4L2 device and asked for the format, size, rate and conversion.
bool openCapture(cv::VideoCapture* cap, const std::string& device, const std::string& format, int width, int height,
                 double fps, bool convert_rgb)
{
  cap->open(device, cv::CAP_V4L2);
  if (!cap->isOpened())
  {
    ROS_FATAL("opencv_camera_baseline: cannot open %s", device.c_str());
    return false;
  }
  cap->set(cv::CAP_PROP_FOURCC, cv::VideoWriter::fourcc(format[0], format[1], format[2], format[3]));
  cap->set(cv::CAP_PROP_FRAME_WIDTH, width);
  cap->set(cv::CAP_PROP_FRAME_HEIGHT, height);
  cap->set(cv::CAP_PROP_FPS, fps);
  cap->set(cv::CAP_PROP_CONVERT_RGB, convert_rgb ? 1 : 0);
  return true;
}

// A copy of the latest grabbed frame if it is new since the last call, else an empty Mat.
cv::Mat takeFresh(std::mutex& mutex, const cv::Mat& latest, bool* fresh, std::atomic<unsigned long long>* copied)
{
  cv::Mat frame;
  std::lock_guard<std::mutex> l(mutex);
  if (*fresh)
  {
    frame = latest.clone();
    *copied += frame.total() * frame.elemSize();
  }
  *fresh = false;
  return frame;
}

// The message for a grabbed frame (null, with a warning, for a frame of neither shape).
sensor_msgs::ImagePtr toMessage(const cv::Mat& frame, const std_msgs::Header& header, std::size_t raw_size, int width,
                                int height, const std::string& encoding)
{
  sensor_msgs::ImagePtr msg;
  if (frame.channels() == 3)
  {
    msg = cv_bridge::CvImage(header, "bgr8", frame).toImageMsg();
  }
  else if (frame.total() * frame.elemSize() == raw_size)
  {
    // Raw bytes (convert_rgb false): reshaped to the image it is.
    const int bytes_per_row = static_cast<int>(raw_size / height);
    cv::Mat rows = frame.reshape(1, height);
    msg = cv_bridge::CvImage(header, "mono8", rows).toImageMsg();
    msg->encoding = encoding;
    msg->width = static_cast<std::uint32_t>(width);
    msg->step = static_cast<std::uint32_t>(bytes_per_row);
  }
  else
  {
    ROS_WARN_THROTTLE(5, "opencv_camera_baseline: unexpected frame %dx%d, %d channels", frame.cols, frame.rows,
                      frame.channels());
  }
  return msg;
}
}  // namespace

int main(int argc, char** argv)
{
  ros::init(argc, argv, "opencv_camera_baseline");
  ros::NodeHandle nh, p("~");
  const std::string device = p.param<std::string>("device", "/dev/video0");
  const int width = p.param("width", 744), height = p.param("height", 480);
  const double fps = p.param("fps", 30.0);
  const std::string format = p.param<std::string>("pixel_format", "GRBG");
  const std::string frame_id = p.param<std::string>("frame_id", "camera");
  const bool convert_rgb = p.param("convert_rgb", true);
  namespace cam = servosila_engineer::camera;
  cam::PixelFormatInfo info;
  if (format.size() != 4 || !cam::lookupPixelFormat(cam::pixelFormatFromName(format), &info))
  {
    ROS_FATAL("opencv_camera_baseline: unsupported pixel_format '%s'", format.c_str());
    return 1;
  }

  cv::VideoCapture cap;
  if (!openCapture(&cap, device, format, width, height, fps, convert_rgb))
    return 1;

  image_transport::ImageTransport it(nh);
  image_transport::Publisher pub = it.advertise("image_raw", 1);
  std::mutex mutex;
  cv::Mat latest;
  bool fresh = false;
  std::atomic<bool> running{true};
  std::atomic<long> grabbed{0};
  // The bytes this program copies itself (not OpenCV's own copies inside read()),
  // for the benchmark's "bytes copied per frame".
  std::atomic<unsigned long long> copied{0};
  long published = 0;
  std::thread grabber(
      [&]
      {
        cv::Mat f;
        while (running && ros::ok())
        {
          if (!cap.read(f) || f.empty())
          {
            ros::WallDuration(0.01).sleep();
            continue;
          }
          ++grabbed;
          std::lock_guard<std::mutex> l(mutex);
          f.copyTo(latest);
          copied += f.total() * f.elemSize();
          fresh = true;
        }
      });
  const std::size_t raw_size = cam::packedFrameSize(cam::pixelFormatFromName(format), width, height);
  ros::Rate rate(fps);
  while (ros::ok())
  {
    const cv::Mat frame = takeFresh(mutex, latest, &fresh, &copied);
    if (!frame.empty())
    {
      std_msgs::Header header;
      header.stamp = ros::Time::now();  // at publish, as these drivers do
      header.frame_id = frame_id;
      const sensor_msgs::ImagePtr msg = toMessage(frame, header, raw_size, width, height, info.encoding);
      if (msg)
      {
        copied += msg->data.size();  // toImageMsg copies the Mat into the message
        pub.publish(msg);
        if (++published % 30 == 0)
          p.setParam("bytes_copied_per_frame", static_cast<double>(copied.load()) / static_cast<double>(published));
      }
    }
    ros::spinOnce();
    rate.sleep();
  }
  running = false;
  grabber.join();
  ROS_INFO("opencv_camera_baseline: %ld frames grabbed", grabbed.load());
  return 0;
}
