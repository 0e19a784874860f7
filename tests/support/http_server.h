#pragma once
// A scripted HTTP/1.1 server on 127.0.0.1 for tests: each connection gets the next scripted
// response (the last one repeats). No outside network is involved.

#include <atomic>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace tsrl::testing {

struct ScriptedResponse {
  int status = 200;
  std::string body;
  std::string content_type = "application/json";
  bool drop_connection = false;  // close without answering (a network error)
  bool hang = false;             // read the request and never answer (a stalled server)
};

class ScriptedHttpServer {
 public:
  explicit ScriptedHttpServer(std::vector<ScriptedResponse> script);
  ~ScriptedHttpServer();
  std::string base_url() const { return "http://127.0.0.1:" + std::to_string(port_); }
  // Request lines seen so far ("GET /v1/archive?... HTTP/1.1").
  std::vector<std::string> requests() const;

 private:
  void Serve();
  std::vector<ScriptedResponse> script_;
  int listen_fd_ = -1;
  int port_ = 0;
  std::atomic<bool> stop_{false};
  std::thread thread_;
  mutable std::mutex mutex_;
  std::vector<std::string> requests_;
  std::vector<int> hung_;  // connections left unanswered, closed at the end
};

}  // namespace tsrl::testing
