#pragma once
// JSON text for the tools' summary files, which are written by hand (no JSON library is a
// dependency).
#include <cstdio>
#include <string>

namespace kinect_mapping
{
// `text` as a JSON string literal: quotes, backslashes and control characters escaped.
inline std::string jsonString(const std::string& text)
{
  std::string quoted = "\"";
  for (const char c : text)
  {
    if (c == '"' || c == '\\')
      quoted += std::string("\\") + c;
    else if (static_cast<unsigned char>(c) < 0x20)
    {
      char escape[8];
      std::snprintf(escape, sizeof(escape), "\\u%04x", c);
      quoted += escape;
    }
    else
      quoted += c;
  }
  return quoted + "\"";
}
}  // namespace kinect_mapping
