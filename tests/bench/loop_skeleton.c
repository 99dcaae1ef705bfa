/* The loop's traffic with nothing else: a baseline for tests/bench/loop_bench.py (issue 15).
 *
 * The same processes, topics, types, QoS and datagrams per step as a realtime `dofc testbed
 * run` without recorder, and no control work: a plant process writes the n sensor samples of
 * step k (one writer, batched, flushed once: one datagram per pair, as plant_node.cc does);
 * each pair process takes its own station's sample, publishes its measurement to the n - 1
 * peers and, once it holds every peer's measurement of step k, publishes its command; the
 * plant times each command from just before its sensor write to when it took the command.
 * Same Cyclone configuration as the nodes (loopback, no multicast, 256 KiB receive buffers).
 * So `dofc` / skeleton = what dofc's own processing (validation, injection layer, gains, plant
 * step, status, supervision) adds to what Cyclone and this machine cost for the pattern.
 *
 * Reaction: "listener" (the pairs and the plant react in Cyclone's receive thread, as ddsperf's
 * listener mode) or "waitset" (a thread woken per delivery, as the nodes' default).
 *
 * Build: idlc -l c idl/dofc.idl && cc -O2 loop_skeleton.c dofc.c -lddsc -lpthread
 * Usage: loop_skeleton plant DOMAIN PARTITION N RATE_HZ STEPS REACTION OUT.json
 *        loop_skeleton pair  DOMAIN PARTITION N STATION REACTION MAX_SECONDS
 * Stations are 1..N. The plant waits (up to 30 s) until every pair's command writer and sensor
 * reader matched, runs STEPS steps, then writes step -1 (stop) and the JSON result:
 *   {"steps", "pairs", "rate_hz", "late", "missing", "latency_us": {p50, p99, p999, max}}
 * with latency over every command that arrived (late ones included, as report.json since issue
 * 15), late = took after the half-period deadline, missing = never arrived for that step.
 * Exit 0 on success, 2 on a DDS error or timeout (the call named on stderr).
 */
#include <pthread.h>
#include <signal.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "dds/dds.h"
#include "dofc.h"

#define MAX_PAIRS 64
#define RING 16 /* steps a pair keeps peers' arrivals for (measurements ahead of the sensor) */

static int64_t mono_ns(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (int64_t)ts.tv_sec * 1000000000 + ts.tv_nsec;
}

static dds_entity_t check(dds_entity_t e, const char* what) {
  if (e < 0) {
    fprintf(stderr, "loop_skeleton: %s: %s\n", what, dds_strretcode(e));
    exit(2);
  }
  return e;
}

static int listener_mode(const char* reaction) {
  if (strcmp(reaction, "listener") == 0) return 1;
  if (strcmp(reaction, "waitset") == 0) return 0;
  fprintf(stderr, "loop_skeleton: reaction '%s', expected listener or waitset\n", reaction);
  exit(3);
}

typedef struct {
  dds_entity_t pp, sensor_t, meas_t, cmd_t;
} net_t;

/* lib/transport/transport_options.cc, HostConfigXml on loopback. */
static net_t join(dds_domainid_t domain) {
  const char* xml =
      "<CycloneDDS><Domain id=\"any\"><General><Interfaces><NetworkInterface "
      "address=\"127.0.0.1\"/></Interfaces><AllowMulticast>false</AllowMulticast></General>"
      "<Discovery><ParticipantIndex>auto</ParticipantIndex><MaxAutoParticipantIndex>63"
      "</MaxAutoParticipantIndex><Peers><Peer address=\"127.0.0.1\"/></Peers></Discovery>"
      "<Sizing><ReceiveBufferSize>256KiB</ReceiveBufferSize></Sizing>"
      "</Domain></CycloneDDS>";
  net_t n;
  check(dds_create_domain(domain, xml), "dds_create_domain");
  n.pp = check(dds_create_participant(domain, NULL, NULL), "dds_create_participant");
  n.sensor_t = check(dds_create_topic(n.pp, &dofc_wire_SensorSample_desc, "skeleton/sensor",
                                      NULL, NULL), "dds_create_topic sensor");
  n.meas_t = check(dds_create_topic(n.pp, &dofc_wire_Measurement_desc, "skeleton/measurement",
                                    NULL, NULL), "dds_create_topic measurement");
  n.cmd_t = check(dds_create_topic(n.pp, &dofc_wire_Command_desc, "skeleton/command", NULL,
                                   NULL), "dds_create_topic command");
  return n;
}

/* The nodes' realtime cycle QoS (topics.hpp): reliable writers, best-effort readers, keep last
 * per key; volatile. */
static dds_entity_t writer(const net_t* n, dds_entity_t topic, const char* partition, int depth) {
  dds_qos_t* q = dds_create_qos();
  dds_qset_partition1(q, partition);
  const dds_entity_t pub = check(dds_create_publisher(n->pp, q, NULL), "dds_create_publisher");
  dds_delete_qos(q);
  q = dds_create_qos();
  dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, DDS_MSECS(100));
  dds_qset_history(q, DDS_HISTORY_KEEP_LAST, depth);
  const dds_entity_t w = check(dds_create_writer(pub, topic, q, NULL), "dds_create_writer");
  dds_delete_qos(q);
  return w;
}

/* Ignores the participant's own writers: a pair's measurement is not delivered back to it
 * (inside dds_write, under the pair's lock, which a listener would take again). */
static dds_entity_t reader(const net_t* n, dds_entity_t topic, const char* partition,
                           dds_listener_t* l) {
  dds_qos_t* q = dds_create_qos();
  dds_qset_partition1(q, partition);
  const dds_entity_t sub = check(dds_create_subscriber(n->pp, q, NULL), "dds_create_subscriber");
  dds_delete_qos(q);
  q = dds_create_qos();
  dds_qset_reliability(q, DDS_RELIABILITY_BEST_EFFORT, 0);
  dds_qset_history(q, DDS_HISTORY_KEEP_LAST, 1);
  dds_qset_ignorelocal(q, DDS_IGNORELOCAL_PARTICIPANT);
  const dds_entity_t r = check(dds_create_reader(sub, topic, q, l), "dds_create_reader");
  dds_delete_qos(q);
  return r;
}

static void wait_matched(dds_entity_t e, int is_writer, int n, const char* what) {
  const int64_t until = mono_ns() + 30000000000LL;
  for (;;) {
    uint32_t count = 0;
    if (is_writer) {
      dds_publication_matched_status_t st;
      check(dds_get_publication_matched_status(e, &st), "dds_get_publication_matched_status");
      count = st.current_count;
    } else {
      dds_subscription_matched_status_t st;
      check(dds_get_subscription_matched_status(e, &st), "dds_get_subscription_matched_status");
      count = st.current_count;
    }
    if ((int)count >= n) return;
    if (mono_ns() > until) {
      fprintf(stderr, "loop_skeleton: %s: %u of %d matched after 30 s\n", what, count, n);
      exit(2);
    }
    dds_sleepfor(DDS_MSECS(10));
  }
}

/* ------------------------------------------------------------------------------ pair */

typedef struct {
  pthread_mutex_t mu;
  int n, station;
  dds_entity_t sensor_r, meas_r, meas_w, cmd_w;
  int64_t cycle;                 /* step of the own sample in hand, -1: none */
  int64_t ring_step[RING];       /* peers' arrivals per step */
  uint64_t ring_mask[RING];
  int answered;
  int64_t sample_time_ns;
  volatile int stop;
  int64_t last_data_ns;
} pair_t;

static uint64_t all_mask(int n) { return n >= 64 ? ~0ULL : ((1ULL << n) - 1); }

static void mark(pair_t* p, int64_t step, uint32_t station) {
  const int slot = (int)(step % RING);
  if (p->ring_step[slot] != step) {
    p->ring_step[slot] = step;
    p->ring_mask[slot] = 0;
  }
  p->ring_mask[slot] |= 1ULL << (station - 1);
}

static void maybe_answer(pair_t* p) {
  if (p->cycle < 0 || p->answered) return;
  const int slot = (int)(p->cycle % RING);
  if (p->ring_step[slot] != p->cycle || p->ring_mask[slot] != all_mask(p->n)) return;
  dofc_wire_Command c;
  memset(&c, 0, sizeof c);
  c.station = (uint32_t)p->station;
  c.step = p->cycle;
  c.sample_time_ns = p->sample_time_ns;
  c.sample_step = p->cycle;
  c.terms_used = (uint32_t)p->n;
  check(dds_write(p->cmd_w, &c), "dds_write command");
  p->answered = 1;
}

/* Takes whatever arrived and runs the pair's step logic; the caller holds p->mu. */
static void pair_cycle(pair_t* p) {
  dofc_wire_SensorSample s[MAX_PAIRS];
  dofc_wire_Measurement m[MAX_PAIRS];
  void* ptr[MAX_PAIRS];
  dds_sample_info_t info[MAX_PAIRS];
  for (int i = 0; i < MAX_PAIRS; ++i) ptr[i] = &s[i];
  int got = check(dds_take(p->sensor_r, ptr, info, MAX_PAIRS, MAX_PAIRS), "dds_take sensor");
  for (int i = 0; i < got; ++i) {
    if (!info[i].valid_data) continue;
    p->last_data_ns = mono_ns();
    if (s[i].step < 0) p->stop = 1;
    if (s[i].station != (uint32_t)p->station || s[i].step <= p->cycle) continue;
    p->cycle = s[i].step;
    p->answered = 0;
    p->sample_time_ns = s[i].source_time_ns;
    dofc_wire_Measurement out;
    memset(&out, 0, sizeof out);
    out.station = (uint32_t)p->station;
    out.step = s[i].step;
    out.sample_step = s[i].step;
    out.sample_time_ns = s[i].source_time_ns;
    out.rate = s[i].rate;
    out.displacement = s[i].displacement;
    check(dds_write(p->meas_w, &out), "dds_write measurement");
    mark(p, s[i].step, (uint32_t)p->station);
  }
  for (int i = 0; i < MAX_PAIRS; ++i) ptr[i] = &m[i];
  got = check(dds_take(p->meas_r, ptr, info, MAX_PAIRS, MAX_PAIRS), "dds_take measurement");
  for (int i = 0; i < got; ++i) {
    if (!info[i].valid_data || m[i].station < 1 || m[i].station > (uint32_t)p->n) continue;
    if (m[i].station == (uint32_t)p->station) continue;
    mark(p, m[i].step, m[i].station);
  }
  maybe_answer(p);
}

static void pair_on_data(dds_entity_t r, void* arg) {
  (void)r;
  pair_t* p = arg;
  pthread_mutex_lock(&p->mu);
  pair_cycle(p);
  pthread_mutex_unlock(&p->mu);
}

static int run_pair(dds_domainid_t domain, const char* part, int n, int station,
                    const char* reaction, double max_s) {
  static pair_t p;
  memset(&p, 0, sizeof p);
  pthread_mutex_init(&p.mu, NULL);
  p.n = n;
  p.station = station;
  p.cycle = -1;
  for (int i = 0; i < RING; ++i) p.ring_step[i] = -1;
  const int listen = listener_mode(reaction);
  const net_t net = join(domain);
  dds_listener_t* l = NULL;
  if (listen) {
    l = dds_create_listener(&p);
    dds_lset_data_available(l, pair_on_data);
  }
  pthread_mutex_lock(&p.mu); /* no callback runs until the writers exist */
  p.sensor_r = reader(&net, net.sensor_t, part, l);
  p.meas_r = reader(&net, net.meas_t, part, l);
  p.meas_w = writer(&net, net.meas_t, part, 64);
  p.cmd_w = writer(&net, net.cmd_t, part, 64);
  pthread_mutex_unlock(&p.mu);
  const dds_entity_t ws = check(dds_create_waitset(net.pp), "dds_create_waitset");
  if (!listen) {
    const dds_entity_t rs[2] = {p.sensor_r, p.meas_r};
    for (int i = 0; i < 2; ++i) {
      const dds_entity_t c =
          check(dds_create_readcondition(rs[i], DDS_ANY_STATE), "dds_create_readcondition");
      check(dds_waitset_attach(ws, c, rs[i]), "dds_waitset_attach");
    }
  }
  const int64_t start = mono_ns();
  p.last_data_ns = start;
  for (;;) {
    if (listen) {
      dds_sleepfor(DDS_MSECS(50));
      pthread_mutex_lock(&p.mu);
    } else {
      check(dds_waitset_wait(ws, NULL, 0, DDS_MSECS(50)), "dds_waitset_wait");
      pthread_mutex_lock(&p.mu);
      pair_cycle(&p);
    }
    const int stop = p.stop || mono_ns() - start > (int64_t)(max_s * 1e9) ||
                     (p.cycle >= 0 && mono_ns() - p.last_data_ns > 3000000000LL);
    pthread_mutex_unlock(&p.mu);
    if (stop) break;
  }
  if (l) {
    dds_set_listener(p.sensor_r, NULL);
    dds_set_listener(p.meas_r, NULL);
    dds_delete_listener(l);
  }
  dds_delete(net.pp);
  return 0;
}

/* ----------------------------------------------------------------------------- plant */

typedef struct {
  pthread_mutex_t mu;
  dds_entity_t cmd_r;
  int n, steps;
  int64_t* t0;       /* per step: CLOCK_MONOTONIC just before the sensor write; 0: not yet */
  int64_t* took_ns;  /* per (step, pair): latency, -1: none */
} plant_t;

static void plant_take(plant_t* p) {
  dofc_wire_Command c[MAX_PAIRS];
  void* ptr[MAX_PAIRS];
  dds_sample_info_t info[MAX_PAIRS];
  for (int i = 0; i < MAX_PAIRS; ++i) ptr[i] = &c[i];
  const int got = check(dds_take(p->cmd_r, ptr, info, MAX_PAIRS, MAX_PAIRS), "dds_take command");
  const int64_t now = mono_ns();
  for (int i = 0; i < got; ++i) {
    if (!info[i].valid_data || c[i].step < 0 || c[i].step >= p->steps) continue;
    if (c[i].station < 1 || c[i].station > (uint32_t)p->n) continue;
    const int64_t k = c[i].step;
    int64_t* slot = &p->took_ns[k * p->n + (c[i].station - 1)];
    if (*slot < 0 && p->t0[k] > 0) *slot = now - p->t0[k];
  }
}

static void plant_on_data(dds_entity_t r, void* arg) {
  (void)r;
  plant_t* p = arg;
  pthread_mutex_lock(&p->mu);
  plant_take(p);
  pthread_mutex_unlock(&p->mu);
}

static int cmp_i64(const void* a, const void* b) {
  const int64_t x = *(const int64_t*)a, y = *(const int64_t*)b;
  return (x > y) - (x < y);
}

static double pct_us(const int64_t* v, size_t count, double q) {
  if (count == 0) return -1;
  size_t i = (size_t)(q * (double)(count - 1) + 0.5);
  return (double)v[i] / 1000.0;
}

static int run_plant(dds_domainid_t domain, const char* part, int n, double rate, int steps,
                     const char* reaction, const char* out_path) {
  static plant_t p;
  memset(&p, 0, sizeof p);
  pthread_mutex_init(&p.mu, NULL);
  p.n = n;
  p.steps = steps;
  p.t0 = calloc((size_t)steps, sizeof(int64_t));
  p.took_ns = malloc((size_t)steps * (size_t)n * sizeof(int64_t));
  if (!p.t0 || !p.took_ns) {
    fprintf(stderr, "loop_skeleton: out of memory\n");
    return 2;
  }
  for (size_t i = 0; i < (size_t)steps * (size_t)n; ++i) p.took_ns[i] = -1;
  const int listen = listener_mode(reaction);
  const net_t net = join(domain);
  dds_listener_t* l = NULL;
  if (listen) {
    l = dds_create_listener(&p);
    dds_lset_data_available(l, plant_on_data);
  }
  p.cmd_r = reader(&net, net.cmd_t, part, l);
  dds_write_set_batch(true); /* copied into the writer at creation (plant_node.cc) */
  const dds_entity_t sensor_w = writer(&net, net.sensor_t, part, 1);
  dds_write_set_batch(false);
  wait_matched(sensor_w, 1, n, "sensor writer: pairs' sensor readers");
  wait_matched(p.cmd_r, 0, n, "command reader: pairs' command writers");
  dds_sleepfor(DDS_MSECS(1000)); /* the pairs' measurement readers and writers match too */
  const dds_entity_t ws = check(dds_create_waitset(net.pp), "dds_create_waitset");
  const dds_entity_t rc =
      check(dds_create_readcondition(p.cmd_r, DDS_ANY_STATE), "dds_create_readcondition");
  if (!listen) check(dds_waitset_attach(ws, rc, p.cmd_r), "dds_waitset_attach");
  const int64_t period = (int64_t)(1e9 / rate + 0.5);
  int64_t next = mono_ns() + period;
  for (int k = 0; k < steps; ++k) {
    struct timespec ts = {(time_t)(next / 1000000000), (long)(next % 1000000000)};
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, NULL) != 0) {
    }
    pthread_mutex_lock(&p.mu);
    p.t0[k] = mono_ns();
    pthread_mutex_unlock(&p.mu);
    for (int i = 1; i <= n; ++i) {
      dofc_wire_SensorSample s;
      memset(&s, 0, sizeof s);
      s.station = (uint32_t)i;
      s.step = k;
      s.source_time_ns = p.t0[k];
      s.rate = 1e-3 * i;
      s.displacement = 1e-4 * k;
      check(dds_write(sensor_w, &s), "dds_write sensor");
    }
    dds_write_flush(sensor_w);
    next += period;
    if (!listen) {
      /* Collect until the next sampling instant (the commands of step k and late ones). */
      for (;;) {
        const int64_t left = next - mono_ns();
        if (left <= 0) break;
        check(dds_waitset_wait(ws, NULL, 0, left), "dds_waitset_wait");
        pthread_mutex_lock(&p.mu);
        plant_take(&p);
        pthread_mutex_unlock(&p.mu);
      }
    }
  }
  dds_sleepfor(DDS_MSECS(200)); /* the last commands */
  dofc_wire_SensorSample stop;
  memset(&stop, 0, sizeof stop);
  stop.step = -1;
  for (int i = 1; i <= n; ++i) {
    stop.station = (uint32_t)i;
    check(dds_write(sensor_w, &stop), "dds_write stop");
  }
  dds_write_flush(sensor_w);
  dds_sleepfor(DDS_MSECS(200));
  pthread_mutex_lock(&p.mu);
  if (l) dds_set_listener(p.cmd_r, NULL);
  const int64_t deadline = period / 2;
  size_t count = 0;
  long late = 0, missing = 0;
  int64_t* lat = malloc((size_t)steps * (size_t)n * sizeof(int64_t));
  for (size_t i = 0; i < (size_t)steps * (size_t)n; ++i) {
    if (p.took_ns[i] < 0) {
      ++missing;
      continue;
    }
    if (p.took_ns[i] > deadline) ++late;
    lat[count++] = p.took_ns[i];
  }
  pthread_mutex_unlock(&p.mu);
  qsort(lat, count, sizeof(int64_t), cmp_i64);
  FILE* f = fopen(out_path, "w");
  if (!f) {
    fprintf(stderr, "loop_skeleton: cannot write %s\n", out_path);
    return 2;
  }
  fprintf(f,
          "{\"steps\": %d, \"pairs\": %d, \"rate_hz\": %g, \"reaction\": \"%s\", \"late\": %ld, "
          "\"missing\": %ld, \"latency_us\": {\"p50\": %.1f, \"p99\": %.1f, \"p999\": %.1f, "
          "\"max\": %.1f, \"samples\": %zu}}\n",
          steps, n, rate, reaction, late, missing, pct_us(lat, count, 0.5),
          pct_us(lat, count, 0.99), pct_us(lat, count, 0.999), pct_us(lat, count, 1.0), count);
  fclose(f);
  if (l) dds_delete_listener(l);
  dds_delete(net.pp);
  return 0;
}

int main(int argc, char** argv) {
  signal(SIGPIPE, SIG_IGN);
  if (argc == 9 && strcmp(argv[1], "plant") == 0) {
    const int n = atoi(argv[4]);
    if (n < 1 || n > MAX_PAIRS) {
      fprintf(stderr, "loop_skeleton: N %d, expected 1..%d\n", n, MAX_PAIRS);
      return 3;
    }
    return run_plant((dds_domainid_t)atoi(argv[2]), argv[3], n, atof(argv[5]), atoi(argv[6]),
                     argv[7], argv[8]);
  }
  if (argc == 8 && strcmp(argv[1], "pair") == 0) {
    const int n = atoi(argv[4]);
    const int station = atoi(argv[5]);
    if (n < 1 || n > MAX_PAIRS || station < 1 || station > n) {
      fprintf(stderr, "loop_skeleton: N %d station %d, expected 1 <= station <= N <= %d\n", n,
              station, MAX_PAIRS);
      return 3;
    }
    return run_pair((dds_domainid_t)atoi(argv[2]), argv[3], n, station, argv[6], atof(argv[7]));
  }
  fprintf(stderr,
          "usage: %s plant DOMAIN PARTITION N RATE_HZ STEPS listener|waitset OUT.json\n"
          "       %s pair DOMAIN PARTITION N STATION listener|waitset MAX_SECONDS\n",
          argv[0], argv[0]);
  return 3;
}
