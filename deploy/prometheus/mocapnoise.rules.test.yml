# `promtool test rules mocapnoise.rules.test.yml` (run by ctest: prometheus_rules).
# Room a is in control. Room b's job checked at 2m was judged "alert" on x at 1 s (t) and on z
# at 10 s (EWMA only). Room c's latest job is a warning with a noise level below its baseline.
# Room e's warning comes from an EWMA (z at 10 s), while another value has the larger session t.
# Room d's job checked at 0m alerted and a good job followed at 4m: the alert stays for the
# hour after the alerted check, then ends (the server keeps the newest alert's series).
# The second test: room r scraped from two replicas of one store (instance r1 and r2): one
# series per room and value, one alert per value.
rule_files:
  - mocapnoise.rules.yml
evaluation_interval: 1m
tests:
  - interval: 1m
    input_series:
      - series: 'mocapnoise_room_check_alert_t{room="a"}'
        values: '3.4x70'
      - series: 'mocapnoise_room_check_verdict{room="a"}'
        values: '0x70'
      - series: 'mocapnoise_room_check_t{room="a",kind="x",estimator="oadev",tau="1s"}'
        values: '1.2x70'
      - series: 'mocapnoise_room_check_ewma_t{room="a",kind="x",estimator="oadev",tau="1s"}'
        values: '0.5x70'
      - series: 'mocapnoise_room_checks_total{room="a",verdict="ok"}'
        values: '1+1x70'
      - series: 'mocapnoise_room_check_alert_t{room="b"}'
        values: '3.4x70'
      - series: 'mocapnoise_room_check_verdict{room="b"}'
        values: '0 0 2x68'
      - series: 'mocapnoise_room_check_t{room="b",kind="x",estimator="oadev",tau="1s"}'
        values: '0.3 0.3 6.25x68'
      - series: 'mocapnoise_room_check_ewma_t{room="b",kind="x",estimator="oadev",tau="1s"}'
        values: '0.1 0.1 1.5x68'
      - series: 'mocapnoise_room_check_t{room="b",kind="z",estimator="oadev",tau="10s"}'
        values: '0.2 0.2 2.0x68'
      - series: 'mocapnoise_room_check_ewma_t{room="b",kind="z",estimator="oadev",tau="10s"}'
        values: '0.4 0.4 3.5x68'
      - series: 'mocapnoise_room_check_t{room="b",kind="y",estimator="oadev",tau="tau0"}'
        values: '0.1 0.1 0.2x68'
      - series: 'mocapnoise_room_last_alert_timestamp_seconds{room="b"}'
        values: '_ _ 120x68'
      - series: 'mocapnoise_room_last_alert_t{room="b",kind="x",estimator="oadev",tau="1s"}'
        values: '_ _ 6.25x68'
      - series: 'mocapnoise_room_last_alert_t{room="b",kind="z",estimator="oadev",tau="10s"}'
        values: '_ _ 3.5x68'
      - series: 'mocapnoise_room_checks_total{room="b",verdict="alert"}'
        values: '0 0 1x68'
      - series: 'mocapnoise_room_check_alert_t{room="c"}'
        values: '3.4x70'
      - series: 'mocapnoise_room_check_verdict{room="c"}'
        values: '1x70'
      - series: 'mocapnoise_room_check_t{room="c",kind="z",estimator="oadev",tau="10s"}'
        values: '-2.5x70'
      - series: 'mocapnoise_room_check_t{room="c",kind="x",estimator="oadev",tau="1s"}'
        values: '1.0x70'
      - series: 'mocapnoise_room_check_alert_t{room="e"}'
        values: '3.4x70'
      - series: 'mocapnoise_room_check_verdict{room="e"}'
        values: '1x70'
      - series: 'mocapnoise_room_check_t{room="e",kind="x",estimator="oadev",tau="1s"}'
        values: '2.8 2.8 2.8 3.0 3.0 3.0 2.8x64'
      - series: 'mocapnoise_room_check_ewma_t{room="e",kind="x",estimator="oadev",tau="1s"}'
        values: '0.5 0.5 0.5 3.9 3.9 3.9 0.5x64'
      - series: 'mocapnoise_room_check_t{room="e",kind="z",estimator="oadev",tau="10s"}'
        values: '2.3x70'
      - series: 'mocapnoise_room_check_ewma_t{room="e",kind="z",estimator="oadev",tau="10s"}'
        values: '3.7x70'
      - series: 'mocapnoise_room_check_alert_t{room="d"}'
        values: '3.4x70'
      - series: 'mocapnoise_room_check_verdict{room="d"}'
        values: '2 2 2 2 0x66'
      - series: 'mocapnoise_room_check_t{room="d",kind="x",estimator="oadev",tau="1s"}'
        values: '5 5 5 5 0.5x66'
      - series: 'mocapnoise_room_last_alert_timestamp_seconds{room="d"}'
        values: '0x70'
      - series: 'mocapnoise_room_last_alert_t{room="d",kind="x",estimator="oadev",tau="1s"}'
        values: '5x70'
      - series: 'mocapnoise_room_fingerprint_mm{room="a",kind="x",estimator="oadev",tau="1s"}'
        values: '0.010x70'
    promql_expr_test:
      - expr: room:mocapnoise_check_t_over_alert:max
        eval_time: 5m
        exp_samples:
          - labels: 'room:mocapnoise_check_t_over_alert:max{room="a"}'
            value: 0.35294117647058826
          - labels: 'room:mocapnoise_check_t_over_alert:max{room="b"}'
            value: 1.8382352941176472
          - labels: 'room:mocapnoise_check_t_over_alert:max{room="c"}'
            value: 0.29411764705882354
          - labels: 'room:mocapnoise_check_t_over_alert:max{room="d"}'
            value: 0.14705882352941177
          - labels: 'room:mocapnoise_check_t_over_alert:max{room="e"}'
            value: 0.8823529411764706
      # Only room b had an alerted check this day.
      - expr: room:mocapnoise_checks_alert:increase1d > bool 0
        eval_time: 10m
        exp_samples:
          - labels: '{room="b"}'
            value: 1
    alert_rule_test:
      # At 1m room d's alert fires; room b has not alerted yet.
      - eval_time: 1m
        alertname: MocapRoomNoiseAboveBaseline
        exp_alerts:
          - exp_labels:
              severity: critical
              room: d
              kind: x
              estimator: oadev
              tau: 1s
            exp_annotations:
              summary: "Room d: x oadev at tau 1s is above the room's baseline (t = 5.0)"
              description: "A job of room d was checked against the room's baseline within the last hour and judged \"alert\". `mocapnoise list --room d` shows it in the check column; `mocapnoise result JOB` shows every checked value."
      # Room d's good job at 4m does not hide its alert; room b fires with no wait.
      - eval_time: 5m
        alertname: MocapRoomNoiseAboveBaseline
        exp_alerts:
          - exp_labels:
              severity: critical
              room: b
              kind: x
              estimator: oadev
              tau: 1s
            exp_annotations:
              summary: "Room b: x oadev at tau 1s is above the room's baseline (t = 6.2)"
              description: "A job of room b was checked against the room's baseline within the last hour and judged \"alert\". `mocapnoise list --room b` shows it in the check column; `mocapnoise result JOB` shows every checked value."
          - exp_labels:
              severity: critical
              room: b
              kind: z
              estimator: oadev
              tau: 10s
            exp_annotations:
              summary: "Room b: z oadev at tau 10s is above the room's baseline (t = 3.5)"
              description: "A job of room b was checked against the room's baseline within the last hour and judged \"alert\". `mocapnoise list --room b` shows it in the check column; `mocapnoise result JOB` shows every checked value."
          - exp_labels:
              severity: critical
              room: d
              kind: x
              estimator: oadev
              tau: 1s
            exp_annotations:
              summary: "Room d: x oadev at tau 1s is above the room's baseline (t = 5.0)"
              description: "A job of room d was checked against the room's baseline within the last hour and judged \"alert\". `mocapnoise list --room d` shows it in the check column; `mocapnoise result JOB` shows every checked value."
      # An hour after its alerted check room d's alert ends; room b's lasts until 62m.
      - eval_time: 61m
        alertname: MocapRoomNoiseAboveBaseline
        exp_alerts:
          - exp_labels:
              severity: critical
              room: b
              kind: x
              estimator: oadev
              tau: 1s
            exp_annotations:
              summary: "Room b: x oadev at tau 1s is above the room's baseline (t = 6.2)"
              description: "A job of room b was checked against the room's baseline within the last hour and judged \"alert\". `mocapnoise list --room b` shows it in the check column; `mocapnoise result JOB` shows every checked value."
          - exp_labels:
              severity: critical
              room: b
              kind: z
              estimator: oadev
              tau: 10s
            exp_annotations:
              summary: "Room b: z oadev at tau 10s is above the room's baseline (t = 3.5)"
              description: "A job of room b was checked against the room's baseline within the last hour and judged \"alert\". `mocapnoise list --room b` shows it in the check column; `mocapnoise result JOB` shows every checked value."
      - eval_time: 63m
        alertname: MocapRoomNoiseAboveBaseline
        exp_alerts: []
      - eval_time: 4m
        alertname: MocapRoomNoiseOffBaseline
        exp_alerts: []
      # Room c's warning names its negative deviation. Room e's warn comes from the EWMA of z
      # at 10 s (session t 2.3, EWMA t 3.7), not from x's larger session t 2.8; from 3m to 5m
      # x's EWMA was on top, and the alert still fires at 6m: its timer is the room's.
      - eval_time: 6m
        alertname: MocapRoomNoiseOffBaseline
        exp_alerts:
          - exp_labels:
              severity: warning
              room: c
            exp_annotations:
              summary: "Room c: z oadev at tau 10s is off the room's baseline (|t| or |EWMA t| = 2.5)"
          - exp_labels:
              severity: warning
              room: e
            exp_annotations:
              summary: "Room e: z oadev at tau 10s is off the room's baseline (|t| or |EWMA t| = 3.7)"
  - interval: 1m
    input_series:
      - series: 'mocapnoise_room_check_alert_t{room="r",instance="r1:9100"}'
        values: '4x20'
      - series: 'mocapnoise_room_check_alert_t{room="r",instance="r2:9100"}'
        values: '4x20'
      - series: 'mocapnoise_room_check_verdict{room="r",instance="r1:9100"}'
        values: '2x20'
      - series: 'mocapnoise_room_check_verdict{room="r",instance="r2:9100"}'
        values: '2x20'
      - series: 'mocapnoise_room_check_t{room="r",kind="x",estimator="oadev",tau="1s",instance="r1:9100"}'
        values: '2x20'
      - series: 'mocapnoise_room_check_t{room="r",kind="x",estimator="oadev",tau="1s",instance="r2:9100"}'
        values: '2x20'
      - series: 'mocapnoise_room_check_ewma_t{room="r",kind="x",estimator="oadev",tau="1s",instance="r1:9100"}'
        values: '5x20'
      - series: 'mocapnoise_room_check_ewma_t{room="r",kind="x",estimator="oadev",tau="1s",instance="r2:9100"}'
        values: '5x20'
      - series: 'mocapnoise_room_fingerprint_mm{room="r",kind="x",estimator="oadev",tau="1s",instance="r1:9100"}'
        values: '0.02x20'
      - series: 'mocapnoise_room_fingerprint_mm{room="r",kind="x",estimator="oadev",tau="1s",instance="r2:9100"}'
        values: '0.02x20'
      - series: 'mocapnoise_room_last_alert_timestamp_seconds{room="r",instance="r1:9100"}'
        values: '0x20'
      - series: 'mocapnoise_room_last_alert_timestamp_seconds{room="r",instance="r2:9100"}'
        values: '0x20'
      - series: 'mocapnoise_room_last_alert_t{room="r",kind="x",estimator="oadev",tau="1s",instance="r1:9100"}'
        values: '5x20'
      - series: 'mocapnoise_room_last_alert_t{room="r",kind="x",estimator="oadev",tau="1s",instance="r2:9100"}'
        values: '5x20'
      # r1 ran the alerted check, r2 none: the sum is the room's one alert.
      - series: 'mocapnoise_room_checks_total{room="r",verdict="alert",instance="r1:9100"}'
        values: '0 1x19'
      - series: 'mocapnoise_room_checks_total{room="r",verdict="alert",instance="r2:9100"}'
        values: '0x20'
    promql_expr_test:
      # An EWMA-decided alert: the session t is half the limit, the EWMA t over it.
      - expr: room:mocapnoise_check_t_over_alert:max
        eval_time: 5m
        exp_samples:
          - labels: 'room:mocapnoise_check_t_over_alert:max{room="r"}'
            value: 0.5
      - expr: room:mocapnoise_check_ewma_t_over_alert:max
        eval_time: 5m
        exp_samples:
          - labels: 'room:mocapnoise_check_ewma_t_over_alert:max{room="r"}'
            value: 1.25
      - expr: room:mocapnoise_checks_alert:increase1d > bool 0
        eval_time: 10m
        exp_samples:
          - labels: '{room="r"}'
            value: 1
    alert_rule_test:
      - eval_time: 5m
        alertname: MocapRoomNoiseAboveBaseline
        exp_alerts:
          - exp_labels:
              severity: critical
              room: r
              kind: x
              estimator: oadev
              tau: 1s
            exp_annotations:
              summary: "Room r: x oadev at tau 1s is above the room's baseline (t = 5.0)"
              description: "A job of room r was checked against the room's baseline within the last hour and judged \"alert\". `mocapnoise list --room r` shows it in the check column; `mocapnoise result JOB` shows every checked value."
