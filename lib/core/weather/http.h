#pragma once
// A minimal HTTP GET over libcurl.

#include <string>

namespace tsrl {

struct HttpResponse {
  long status = 0;  // 0 when no response arrived
  std::string body;
  std::string error;  // curl's message when the transfer failed (network, timeout)
  bool transport_ok() const { return error.empty(); }
};

HttpResponse HttpGet(const std::string& url, double timeout_s);

// Percent-encodes a query value.
std::string UrlEncode(const std::string& value);

}  // namespace tsrl
