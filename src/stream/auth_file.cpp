#include "servosila_engineer/stream/auth_file.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cctype>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <stdexcept>
#include <string>
#include <vector>

namespace servosila_engineer
{
namespace stream
{
namespace
{
std::string trim(const std::string& s)
{
  const auto b = s.find_first_not_of(" \t\r\n\f\v");
  if (b == std::string::npos)
    return "";
  const auto e = s.find_last_not_of(" \t\r\n\f\v");
  return s.substr(b, e - b + 1);
}

bool allHex(const std::string& s)
{
  for (const char c : s)
  {
    if (!std::isxdigit(static_cast<unsigned char>(c)))
      return false;
  }
  return !s.empty();
}

std::vector<std::string> splitColons(const std::string& s)
{
  std::vector<std::string> out;
  std::size_t start = 0;
  while (true)
  {
    const auto c = s.find(':', start);
    out.push_back(s.substr(start, c == std::string::npos ? std::string::npos : c - start));
    if (c == std::string::npos)
      break;
    start = c + 1;
  }
  return out;
}

std::string octal(unsigned mode)
{
  char buf[8];
  std::snprintf(buf, sizeof buf, "%04o", mode & 07777U);
  return buf;
}

// Who may touch the file besides its owner, most exposed first ("" if nobody).
std::string exposure(unsigned mode)
{
  if (mode & S_IROTH)
    return "others can read it";
  if (mode & S_IWOTH)
    return "others can write it";
  if (mode & S_IRGRP)
    return "group can read it";
  if (mode & S_IWGRP)
    return "group can write it";
  return "";
}

// The whole file, after its permission check; throws naming the file.
std::string readChecked(const std::string& path)
{
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0)
    throw std::runtime_error(path + ": cannot read: " + std::strerror(errno));
  struct stat st
  {
  };
  if (::fstat(fd, &st) != 0)
  {
    const int e = errno;
    ::close(fd);
    throw std::runtime_error(path + ": cannot read: " + std::strerror(e));
  }
  if (!S_ISREG(st.st_mode))
  {
    ::close(fd);
    throw std::runtime_error(path + ": cannot read: not a regular file");
  }
  const std::string who = exposure(static_cast<unsigned>(st.st_mode));
  if (!who.empty())
  {
    ::close(fd);
    throw std::runtime_error(path + ": permissions " + octal(static_cast<unsigned>(st.st_mode)) + " are too open (" +
                             who + "); chmod 600 " + path);
  }
  std::string text;
  char buf[4096];
  while (true)
  {
    const ssize_t n = ::read(fd, buf, sizeof buf);
    if (n < 0)
    {
      if (errno == EINTR)
        continue;
      const int e = errno;
      ::close(fd);
      throw std::runtime_error(path + ": cannot read: " + std::strerror(e));
    }
    if (n == 0)
      break;
    text.append(buf, static_cast<std::size_t>(n));
    if (text.size() > (1U << 20))
    {
      ::close(fd);
      throw std::runtime_error(path + ": cannot read: larger than 1 MiB, not an auth file");
    }
  }
  ::close(fd);
  return text;
}

}  // namespace

std::vector<AuthEntry> readAuthFile(const std::string& path)
{
  const std::string text = readChecked(path);
  std::vector<AuthEntry> entries;
  int n = 0;
  std::size_t pos = 0;
  while (pos < text.size())
  {
    auto nl = text.find('\n', pos);
    if (nl == std::string::npos)
      nl = text.size();
    const std::string line = trim(text.substr(pos, nl - pos));
    pos = nl + 1;
    ++n;
    if (line.empty() || line[0] == '#')
      continue;
    const std::string where = path + ":" + std::to_string(n) + ": ";
    const auto colon = line.find(':');
    if (colon == std::string::npos)
      throw std::runtime_error(where + "expected user:password or user:realm:HA1 (htdigest), found no ':'");
    AuthEntry e;
    e.line = n;
    e.user = line.substr(0, colon);
    if (e.user.empty())
      throw std::runtime_error(where + "empty user");
    const auto fields = splitColons(line);
    if (fields.size() == 3 && allHex(fields[2]))
    {
      if (fields[2].size() == 32)
      {
        if (fields[1].empty())
          throw std::runtime_error(where + "empty realm in an htdigest line (user:realm:HA1)");
        e.realm = fields[1];
        e.ha1 = fields[2];
        for (auto& c : e.ha1)
          c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
        entries.push_back(std::move(e));
        continue;
      }
      // Looks like a damaged htdigest line (a truncated or lengthened hash), not a password.
      if (fields[2].size() >= 16)
        throw std::runtime_error(where + "bad HA1: " + std::to_string(fields[2].size()) +
                                 " hex digits, an htdigest hash has 32");
    }
    e.password = line.substr(colon + 1);
    if (e.password.empty())
      throw std::runtime_error(where + "empty password for user '" + e.user + "'");
    entries.push_back(std::move(e));
  }
  if (entries.empty())
    throw std::runtime_error(path + ": no user in the file");
  return entries;
}

Credentials clientCredentials(const std::string& path)
{
  for (const auto& e : readAuthFile(path))
  {
    if (!e.password.empty())
      return {e.user, e.password};
  }
  throw std::runtime_error(path + ": a client needs user:password lines, not htdigest hashes");
}

}  // namespace stream
}  // namespace servosila_engineer
