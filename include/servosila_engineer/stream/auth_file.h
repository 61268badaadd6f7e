// RTSP credentials files: one parser for the server (video_streamer) and the client
// (stream_client, the GUI). ROS-free, no GStreamer.
//
// A line is one of:
//   user:realm:HA1    as written by `htdigest` (Apache): HA1 = MD5(user:realm:password),
//                     32 hex digits. The server admits the user by digest through the realm;
//                     the password itself is not in the file.
//   user:password     legacy: the password in clear (a client needs this kind).
// The rule telling them apart: a line with exactly three ':'-separated fields whose third
// field is 32 hex digits is an htdigest line; any other line is user:password, the
// password being everything after the FIRST ':' (so a password may contain ':'; a
// password that itself looks like "realm:<32 hex>" cannot be written in a file).
// '#' comment lines and blank lines are skipped; a line's surrounding whitespace (and a
// trailing '\r') is trimmed. No message ever contains a password or a HA1.
#pragma once

#include <string>
#include <vector>

namespace servosila_engineer
{
namespace stream
{
struct AuthEntry
{
  std::string user;
  std::string realm;     ///< htdigest lines only ("" for user:password lines)
  std::string password;  ///< user:password lines only
  std::string ha1;       ///< htdigest lines only: MD5(user:realm:password), 32 lowercase hex
  int line = 0;          ///< 1-based line number in the file
};

/// Reads an auth file: htdigest lines "user:realm:HA1" (as written by `htdigest`),
/// or legacy "user:password" lines; '#' comments and blank lines skipped; surrounding
/// whitespace of a line trimmed. Throws std::runtime_error with "<file>:<line>: <reason>"
/// for a malformed line (empty user, empty password, bad HA1), "<file>: cannot read: <strerror>",
/// "<file>: no user in the file", and refuses a file that group or others can read or write
/// (as ssh refuses a private key): "<file>: permissions 0644 are too open (others can read it); chmod 600 <file>".
std::vector<AuthEntry> readAuthFile(const std::string& path);

struct Credentials
{
  std::string user, password;
};

/// For a client: the first entry with a password (readAuthFile's checks apply); throws naming
/// the file if it holds only HA1 hashes ("a client needs user:password lines, not htdigest hashes").
Credentials clientCredentials(const std::string& path);

}  // namespace stream
}  // namespace servosila_engineer
