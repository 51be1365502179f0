#include "child_process.h"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <fstream>

extern char** environ;

namespace facesynth::detail {

int ChildProcess::start(const std::vector<std::string>& arguments, PipeTo pipe, const std::filesystem::path& log) {
  std::vector<std::string> copies = arguments;
  std::vector<char*> argv;
  for (std::string& argument : copies) argv.push_back(argument.data());
  argv.push_back(nullptr);
  int fds[2];
  if (::pipe2(fds, O_CLOEXEC) != 0) return errno;
  const bool to_stdin = pipe == PipeTo::child_stdin;
  const int child_end = to_stdin ? fds[0] : fds[1], own_end = to_stdin ? fds[1] : fds[0];
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, child_end, to_stdin ? STDIN_FILENO : STDOUT_FILENO);
  posix_spawn_file_actions_addopen(&actions, to_stdin ? STDOUT_FILENO : STDIN_FILENO, "/dev/null",
                                   to_stdin ? O_WRONLY : O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&actions, STDERR_FILENO, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  const int spawned = posix_spawnp(&pid_, argv[0], &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  ::close(child_end);
  if (spawned != 0) {
    ::close(own_end);
    pid_ = -1;
    return spawned;
  }
  pipe_ = own_end;
  return 0;
}

void ChildProcess::stop() {
  if (pid_ > 0) ::kill(pid_, SIGTERM);
  wait();
}

std::size_t ChildProcess::read(void* bytes, std::size_t size) {
  auto* out = static_cast<char*>(bytes);
  std::size_t done = 0;
  while (done < size) {
    const ssize_t got = ::read(pipe_, out + done, size - done);
    if (got < 0 && errno == EINTR) continue;
    if (got <= 0) break;
    done += static_cast<std::size_t>(got);
  }
  return done;
}

bool ChildProcess::write(const void* bytes, std::size_t size) {
  sigset_t pipe_signal, previous;
  sigemptyset(&pipe_signal);
  sigaddset(&pipe_signal, SIGPIPE);
  pthread_sigmask(SIG_BLOCK, &pipe_signal, &previous);
  const auto* in = static_cast<const char*>(bytes);
  bool ok = true;
  while (size > 0) {
    const ssize_t written = ::write(pipe_, in, size);
    if (written < 0 && errno == EINTR) continue;
    if (written <= 0) {
      ok = false;
      break;
    }
    in += written;
    size -= static_cast<std::size_t>(written);
  }
  if (!ok) {
    const timespec zero{0, 0};
    while (sigtimedwait(&pipe_signal, nullptr, &zero) > 0) {
    }
  }
  pthread_sigmask(SIG_SETMASK, &previous, nullptr);
  return ok;
}

int ChildProcess::wait() {
  if (pipe_ >= 0) ::close(pipe_), pipe_ = -1;
  int status = 0;
  if (pid_ > 0) {
    while (waitpid(pid_, &status, 0) < 0 && errno == EINTR) {
    }
    pid_ = -1;
  }
  return status;
}

bool ChildProcess::succeeded(int status) { return WIFEXITED(status) && WEXITSTATUS(status) == 0; }

std::string last_line(const std::filesystem::path& log) {
  std::ifstream in(log);
  std::string line, last;
  while (std::getline(in, line))
    if (!line.empty()) last = line;
  return last.empty() ? "no message" : last;
}

std::filesystem::path temporary_log(const std::string& purpose) {
  static std::atomic<unsigned> count{0};
  std::error_code error;
  std::filesystem::path folder = std::filesystem::temp_directory_path(error);
  if (error) folder = "/tmp";
  return folder / ("facesynth-" + purpose + "-" + std::to_string(::getpid()) + "-" + std::to_string(count++) + ".log");
}

}  // namespace facesynth::detail
