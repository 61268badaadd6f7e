// A file written so that a crash or a power cut at any moment leaves either the old
// contents or the new, never an empty or half file: missing folders created, the text
// written to a temporary file beside it and fsync'ed, renamed over the file, and the
// folder fsync'ed (the rename itself durable). Used for a camera's calibration and the
// bridge's e-stop latch. ROS-free, header-only.
#pragma once

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <string>

namespace servosila_engineer
{
namespace detail
{
/// mkdir -p: "" or why, naming the folder.
inline std::string makeFolders(const std::string& dir)
{
  if (dir.empty())
    return "";
  struct stat st
  {
  };
  if (::stat(dir.c_str(), &st) == 0)
    return S_ISDIR(st.st_mode) ? "" : dir + " is not a folder";
  const std::size_t slash = dir.find_last_of('/');
  if (slash != std::string::npos && slash > 0)
  {
    std::string e = makeFolders(dir.substr(0, slash));
    if (!e.empty())
      return e;
  }
  if (::mkdir(dir.c_str(), 0755) != 0 && errno != EEXIST)
    return "cannot create " + dir + ": " + std::strerror(errno);
  return "";
}

/// text into a new file at path, fsync'ed: "" or errno's text.
inline std::string writeAndSync(const std::string& path, const std::string& text)
{
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0)
    return std::strerror(errno);
  std::size_t done = 0;
  while (done < text.size())
  {
    const ssize_t n = ::write(fd, text.data() + done, text.size() - done);
    if (n < 0 && errno == EINTR)
      continue;
    if (n <= 0)
    {
      std::string why = std::strerror(n < 0 ? errno : EIO);
      ::close(fd);
      return why;
    }
    done += static_cast<std::size_t>(n);
  }
  const bool synced = ::fsync(fd) == 0;
  std::string why = synced ? "" : std::strerror(errno);
  if (::close(fd) != 0 && why.empty())
    why = std::strerror(errno);
  return why;
}
}  // namespace detail

/// "" on success, else "cannot write PATH: why" (or "cannot create FOLDER: why").
inline std::string writeFileDurably(const std::string& path, const std::string& text)
{
  const std::size_t slash = path.find_last_of('/');
  const std::string dir = slash == std::string::npos ? std::string(".") : (slash == 0 ? "/" : path.substr(0, slash));
  std::string e = detail::makeFolders(slash == std::string::npos ? std::string() : dir);
  if (!e.empty())
    return "cannot write " + path + ": " + e;
  const std::string tmp = path + ".tmp" + std::to_string(::getpid());
  e = detail::writeAndSync(tmp, text);
  if (e.empty() && std::rename(tmp.c_str(), path.c_str()) != 0)
    e = std::strerror(errno);
  if (!e.empty())
  {
    std::remove(tmp.c_str());
    return "cannot write " + path + ": " + e;
  }
  const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dfd < 0)
    return "cannot write " + path + ": cannot open its folder: " + std::strerror(errno);
  const bool synced = ::fsync(dfd) == 0;
  const std::string why = synced ? "" : std::strerror(errno);
  ::close(dfd);
  return synced ? "" : "cannot write " + path + ": cannot fsync its folder: " + why;
}

}  // namespace servosila_engineer
