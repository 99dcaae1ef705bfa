/* Passive per-hop probe for tests/bench/loop_bench.py (not part of the dofc build).
 *
 * Joins a running testbed (domain + partition from DIR/run.json) with the same loopback
 * configuration the nodes use (lib/transport/transport_options.cc), subscribes best-effort to
 * dofc/sensor, dofc/measurement and dofc/command and writes one CSV line per sample:
 *
 *   topic,station,step,src_ns,sample_ns,dds_src_ns,recv_ns
 *
 *   topic      s (sensor), m (measurement), c (command)
 *   src_ns     the sample's source_time_ns field (sensor: plant's sampling time; measurement:
 *              when the pair took the sensor sample and forwarded it; command: when the pair
 *              published the command), CLOCK_REALTIME
 *   sample_ns  the sensor time the sample answers (measurement, command); 0 for sensor samples
 *   dds_src_ns the DDS source timestamp (taken inside dds_write, i.e. when that write started)
 *   recv_ns    CLOCK_REALTIME when this probe took it (a fourth, idle-ish, receiver)
 *
 * The per-hop times come from the nodes' own timestamps (src_ns/dds_src_ns), not from when this
 * probe receives; but every writer now also sends to this participant (one more unicast
 * destination per write), which loop_bench.py measures by comparing with a run without it.
 *
 * Build: idlc -l c idl/dofc.idl && cc -O2 loop_probe.c dofc.c -lddsc
 * Usage: loop_probe DOMAIN PARTITION OUT.csv MAX_SECONDS [IDLE_SECONDS]
 *   exits MAX_SECONDS after start, or IDLE_SECONDS (default 2) after the last sample once data
 *   has been seen, or on SIGINT/SIGTERM.
 */
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "dds/dds.h"
#include "dofc.h"

#define BATCH 256

typedef struct {
  char topic;
  uint32_t station;
  int64_t step, src_ns, sample_ns, dds_src_ns, recv_ns;
} record_t;

static volatile sig_atomic_t g_stop = 0;
static void on_signal(int sig) {
  (void)sig;
  g_stop = 1;
}

static int64_t realtime_ns(void) {
  struct timespec ts;
  clock_gettime(CLOCK_REALTIME, &ts);
  return (int64_t)ts.tv_sec * 1000000000 + ts.tv_nsec;
}

static record_t* g_rec = NULL;
static size_t g_n = 0, g_cap = 0;
static void push(record_t r) {
  if (g_n == g_cap) {
    g_cap = g_cap ? 2 * g_cap : 65536;
    g_rec = realloc(g_rec, g_cap * sizeof(record_t));
    if (!g_rec) {
      fprintf(stderr, "loop_probe: out of memory\n");
      exit(2);
    }
  }
  g_rec[g_n++] = r;
}

static dds_entity_t check(dds_entity_t e, const char* what) {
  if (e < 0) {
    fprintf(stderr, "loop_probe: %s: %s\n", what, dds_strretcode(e));
    exit(2);
  }
  return e;
}

int main(int argc, char** argv) {
  if (argc < 5) {
    fprintf(stderr, "usage: %s DOMAIN PARTITION OUT.csv MAX_SECONDS [IDLE_SECONDS]\n", argv[0]);
    return 3;
  }
  const dds_domainid_t domain = (dds_domainid_t)atoi(argv[1]);
  const char* partition = argv[2];
  const char* out_path = argv[3];
  const double max_s = atof(argv[4]);
  const double idle_s = argc > 5 ? atof(argv[5]) : 2.0;
  signal(SIGINT, on_signal);
  signal(SIGTERM, on_signal);

  /* The nodes' loopback configuration (transport_options.cc, kMaxAutoParticipantIndex 63). */
  const char* xml =
      "<CycloneDDS><Domain id=\"any\"><General><Interfaces><NetworkInterface "
      "address=\"127.0.0.1\"/></Interfaces><AllowMulticast>false</AllowMulticast></General>"
      "<Discovery><ParticipantIndex>auto</ParticipantIndex><MaxAutoParticipantIndex>63"
      "</MaxAutoParticipantIndex><Peers><Peer address=\"127.0.0.1\"/></Peers></Discovery>"
      "</Domain></CycloneDDS>";
  const dds_entity_t dom = check(dds_create_domain(domain, xml), "dds_create_domain");
  const dds_entity_t pp = check(dds_create_participant(domain, NULL, NULL), "participant");
  dds_qos_t* sq = dds_create_qos();
  dds_qset_partition1(sq, partition);
  const dds_entity_t sub = check(dds_create_subscriber(pp, sq, NULL), "subscriber");
  dds_delete_qos(sq);

  dds_qos_t* rq = dds_create_qos();
  dds_qset_reliability(rq, DDS_RELIABILITY_BEST_EFFORT, 0);
  dds_qset_durability(rq, DDS_DURABILITY_VOLATILE);
  dds_qset_history(rq, DDS_HISTORY_KEEP_LAST, 64);
  const dds_entity_t ts = check(
      dds_create_topic(pp, &dofc_wire_SensorSample_desc, "dofc/sensor", NULL, NULL), "topic s");
  const dds_entity_t tm = check(
      dds_create_topic(pp, &dofc_wire_Measurement_desc, "dofc/measurement", NULL, NULL), "topic m");
  const dds_entity_t tc = check(
      dds_create_topic(pp, &dofc_wire_Command_desc, "dofc/command", NULL, NULL), "topic c");
  const dds_entity_t rs = check(dds_create_reader(sub, ts, rq, NULL), "reader s");
  const dds_entity_t rm = check(dds_create_reader(sub, tm, rq, NULL), "reader m");
  const dds_entity_t rc = check(dds_create_reader(sub, tc, rq, NULL), "reader c");
  dds_delete_qos(rq);

  const dds_entity_t ws = check(dds_create_waitset(pp), "waitset");
  const dds_entity_t readers[3] = {rs, rm, rc};
  for (int i = 0; i < 3; ++i) {
    const dds_entity_t cond =
        check(dds_create_readcondition(readers[i], DDS_ANY_STATE), "readcondition");
    check(dds_waitset_attach(ws, cond, readers[i]), "attach");
  }

  static dofc_wire_SensorSample s_buf[BATCH];
  static dofc_wire_Measurement m_buf[BATCH];
  static dofc_wire_Command c_buf[BATCH];
  void* s_ptr[BATCH];
  void* m_ptr[BATCH];
  void* c_ptr[BATCH];
  dds_sample_info_t info[BATCH];
  for (int i = 0; i < BATCH; ++i) {
    s_ptr[i] = &s_buf[i];
    m_ptr[i] = &m_buf[i];
    c_ptr[i] = &c_buf[i];
  }

  const int64_t t_start = realtime_ns();
  int64_t t_last = 0;
  while (!g_stop) {
    const int64_t now0 = realtime_ns();
    if ((double)(now0 - t_start) > max_s * 1e9) break;
    if (t_last != 0 && (double)(now0 - t_last) > idle_s * 1e9) break;
    dds_waitset_wait(ws, NULL, 0, DDS_MSECS(100));
    const int64_t recv = realtime_ns();
    int n = dds_take(rs, s_ptr, info, BATCH, BATCH);
    for (int i = 0; i < n; ++i) {
      if (!info[i].valid_data) continue;
      push((record_t){'s', s_buf[i].station, s_buf[i].step, s_buf[i].source_time_ns, 0,
                      info[i].source_timestamp, recv});
      t_last = recv;
    }
    n = dds_take(rm, m_ptr, info, BATCH, BATCH);
    for (int i = 0; i < n; ++i) {
      if (!info[i].valid_data) continue;
      push((record_t){'m', m_buf[i].station, m_buf[i].step, m_buf[i].source_time_ns,
                      m_buf[i].sample_time_ns, info[i].source_timestamp, recv});
      t_last = recv;
    }
    n = dds_take(rc, c_ptr, info, BATCH, BATCH);
    for (int i = 0; i < n; ++i) {
      if (!info[i].valid_data) continue;
      push((record_t){'c', c_buf[i].station, c_buf[i].step, c_buf[i].source_time_ns,
                      c_buf[i].sample_time_ns, info[i].source_timestamp, recv});
      t_last = recv;
    }
  }
  dds_delete(pp);
  dds_delete(dom);

  FILE* f = fopen(out_path, "w");
  if (!f) {
    perror(out_path);
    return 2;
  }
  fprintf(f, "topic,station,step,src_ns,sample_ns,dds_src_ns,recv_ns\n");
  for (size_t i = 0; i < g_n; ++i) {
    const record_t* r = &g_rec[i];
    fprintf(f, "%c,%u,%lld,%lld,%lld,%lld,%lld\n", r->topic, r->station, (long long)r->step,
            (long long)r->src_ns, (long long)r->sample_ns, (long long)r->dds_src_ns,
            (long long)r->recv_ns);
  }
  fclose(f);
  fprintf(stderr, "loop_probe: %zu samples -> %s\n", g_n, out_path);
  return 0;
}
