/* Platform floor for tests/bench/loop_bench.py (not part of the dofc build): a plain UDP
 * ping-pong on 127.0.0.1 between two processes, no DDS. The parent sends a 48-byte datagram
 * every PERIOD_US microseconds (absolute CLOCK_MONOTONIC schedule) to a child blocked in recv(),
 * which answers at once; the parent blocks in recv() for the answer.
 *
 * Prints one JSON object: round trip and the duration of the parent's sendto() call (on this kind
 * of VM a datagram to a sleeping process includes waking it up), percentiles in microseconds.
 *
 * Build: cc -O2 udp_pingpong.c -o udp_pingpong
 * Usage: udp_pingpong PERIOD_US COUNT      (PERIOD_US 0: next ping as soon as the pong is back)
 */
#include <arpa/inet.h>
#include <netinet/in.h>
#include <stdio.h>
#include <stdlib.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

static int64_t mono_ns(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return (int64_t)t.tv_sec * 1000000000 + t.tv_nsec;
}

static int cmp(const void* x, const void* y) {
  const double d = *(const double*)x - *(const double*)y;
  return d < 0 ? -1 : d > 0;
}

static double pct(const double* v, int n, double q) {
  int i = (int)(q * n);
  return v[i < n ? i : n - 1];
}

static int bound_socket(struct sockaddr_in* a) {
  const int s = socket(AF_INET, SOCK_DGRAM, 0);
  a->sin_family = AF_INET;
  a->sin_addr.s_addr = inet_addr("127.0.0.1");
  a->sin_port = 0;
  socklen_t l = sizeof *a;
  if (s < 0 || bind(s, (struct sockaddr*)a, sizeof *a) != 0 ||
      getsockname(s, (struct sockaddr*)a, &l) != 0) {
    perror("udp_pingpong: socket");
    exit(2);
  }
  return s;
}

int main(int argc, char** argv) {
  if (argc < 3) {
    fprintf(stderr, "usage: %s PERIOD_US COUNT\n", argv[0]);
    return 3;
  }
  const int64_t period_ns = (int64_t)atoi(argv[1]) * 1000;
  const int n = atoi(argv[2]);
  struct sockaddr_in pong_addr = {0}, ping_addr = {0};
  const int pong_sock = bound_socket(&pong_addr);
  const int ping_sock = bound_socket(&ping_addr);
  const pid_t child = fork();
  if (child == 0) {
    char buf[64];
    for (;;) {
      if (recv(pong_sock, buf, sizeof buf, 0) <= 0 || buf[0] == 1) _exit(0);
      sendto(pong_sock, buf, 48, 0, (struct sockaddr*)&ping_addr, sizeof ping_addr);
    }
  }
  double* rtt = malloc(sizeof(double) * (size_t)n);
  double* send = malloc(sizeof(double) * (size_t)n);
  char buf[64] = {0};
  int64_t next = mono_ns() + 10000000;
  for (int i = 0; i < n; ++i) {
    if (period_ns > 0) {
      next += period_ns;
      struct timespec ts = {next / 1000000000, next % 1000000000};
      clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, NULL);
    }
    const int64_t t0 = mono_ns();
    sendto(ping_sock, buf, 48, 0, (struct sockaddr*)&pong_addr, sizeof pong_addr);
    const int64_t t1 = mono_ns();
    recv(ping_sock, buf, sizeof buf, 0);
    const int64_t t2 = mono_ns();
    send[i] = (double)(t1 - t0) / 1e3;
    rtt[i] = (double)(t2 - t0) / 1e3;
  }
  buf[0] = 1;
  sendto(ping_sock, buf, 48, 0, (struct sockaddr*)&pong_addr, sizeof pong_addr);
  waitpid(child, NULL, 0);
  qsort(rtt, (size_t)n, sizeof(double), cmp);
  qsort(send, (size_t)n, sizeof(double), cmp);
  printf("{\"period_us\": %lld, \"count\": %d, \"rtt_us\": {\"p50\": %.2f, \"p90\": %.2f, "
         "\"p99\": %.2f, \"max\": %.2f}, \"sendto_us\": {\"p50\": %.2f, \"p90\": %.2f, "
         "\"p99\": %.2f}}\n",
         (long long)(period_ns / 1000), n, pct(rtt, n, 0.5), pct(rtt, n, 0.9), pct(rtt, n, 0.99),
         rtt[n - 1], pct(send, n, 0.5), pct(send, n, 0.9), pct(send, n, 0.99));
  return 0;
}
