# Prometheus rules for mocapnoised's room checks (README: "Watching a room over time").
# The server exports, per room with a baseline:
#   mocapnoise_room_check_verdict{room}                       latest job's check: 0 ok, 1 warn, 2 alert
#   mocapnoise_room_check_t{room,kind,estimator,tau}          that job's deviation (Student t)
#   mocapnoise_room_check_ewma_t{room,kind,estimator,tau}     the EWMA over the checked jobs
#   mocapnoise_room_fingerprint_mm{room,kind,estimator,tau}   the fingerprint value, mm
#   mocapnoise_room_check_alert_t{room}                       the alert critical value used
#   mocapnoise_room_last_alert_timestamp_seconds{room}        when the newest alerted check ran
#   mocapnoise_room_last_alert_t{room,kind,estimator,tau}     its values over the limit: max(t, EWMA t)
#   mocapnoise_room_checks_total{room,verdict}                checks since the server started
# "Latest" is the newest job checked (by job id), not the last to finish. The verdict is decided
# by the server (t or EWMA above the alert value); the alerts below only report it and name the
# fingerprint value that decided it.
# Replicas on one PostgreSQL store each export the store's checks (an instance label apart):
# every rule aggregates by room (and value) before it joins or alerts, so two scraped replicas
# give one series and one alert, not "duplicate series for the match group".
groups:
  - name: mocapnoise-room-records
    rules:
      # How far the worst value of the room's latest job is from its baseline, in units of the
      # alert limit, one series per room for dashboards: the session t alone (>= 1: the job
      # alerted on its own deviation) and the EWMA t (>= 1: the job alerted on the drift over
      # the sessions since the baseline). The server's alert is either of them: a job whose
      # EWMA alone crossed has t_over_alert below 1 and ewma_t_over_alert at 1 or more.
      - record: room:mocapnoise_check_t_over_alert:max
        expr: >
          max by (room) (
            max by (room, kind, estimator, tau) (mocapnoise_room_check_t)
            / on (room) group_left max by (room) (mocapnoise_room_check_alert_t)
          )
      - record: room:mocapnoise_check_ewma_t_over_alert:max
        expr: >
          max by (room) (
            max by (room, kind, estimator, tau) (mocapnoise_room_check_ewma_t)
            / on (room) group_left max by (room) (mocapnoise_room_check_alert_t)
          )
      # Checks judged alert in the last day, per room (the counter restarts with the server;
      # increase() takes care of that). Each replica counts the checks it ran: the sum is the
      # room's.
      - record: room:mocapnoise_checks_alert:increase1d
        expr: >
          sum by (room) (increase(mocapnoise_room_checks_total{verdict="alert"}[1d]))
      # Fingerprint change over a week, as a ratio (1 = unchanged), for drift dashboards.
      - record: room_kind_tau:mocapnoise_fingerprint_mm:ratio_7d
        expr: >
          max by (room, kind, estimator, tau) (mocapnoise_room_fingerprint_mm)
          / max by (room, kind, estimator, tau) (mocapnoise_room_fingerprint_mm offset 7d)

  - name: mocapnoise-room-alerts
    rules:
      # One alert per fingerprint value over the limit in the room's newest alerted check, for
      # an hour after that check. It keys on the alert itself, not on the latest job: a room
      # checks several jobs a minute in a watch-dir batch, and the good jobs after a bad one
      # must not hide it. A newer alerted check replaces it; the hour is the window in which a
      # lab engineer can still act on the session (change it here to suit the lab).
      - alert: MocapRoomNoiseAboveBaseline
        expr: >
          max by (room, kind, estimator, tau) (mocapnoise_room_last_alert_t)
          and on (room)
          (time() - max by (room) (mocapnoise_room_last_alert_timestamp_seconds) < 3600)
        labels:
          severity: critical
        annotations:
          summary: >-
            Room {{ $labels.room }}: {{ $labels.kind }} {{ $labels.estimator }} at tau
            {{ $labels.tau }} is above the room's baseline (t = {{ printf "%.1f" $value }})
          description: >-
            A job of room {{ $labels.room }} was checked against the room's baseline within
            the last hour and judged "alert". `mocapnoise list --room {{ $labels.room }}` shows
            it in the check column; `mocapnoise result JOB` shows every checked value.
      # A warning is one alert per room judged warn; it keys on the room's verdict alone, so
      # its `for:` timer runs on while the value that decides it moves (a new warn job, another
      # tau on top). The summary names the value the server judged: the largest of |t| and
      # |EWMA t| over the room's values (either sign: a noise level clearly below the baseline
      # is a warning too, it usually means another setup or filtering).
      - alert: MocapRoomNoiseOffBaseline
        expr: >
          max by (room) (mocapnoise_room_check_verdict) == 1
        for: 5m
        labels:
          severity: warning
        annotations:
          summary: >-
            Room {{ $labels.room }}:
            {{- with printf `topk(1, max by (kind, estimator, tau) (abs(mocapnoise_room_check_t{room="%s"}) or label_replace(abs(mocapnoise_room_check_ewma_t{room="%s"}), "stat", "ewma", "", "")))` $labels.room $labels.room | query }}
            {{- with first . }} {{ .Labels.kind }} {{ .Labels.estimator }} at tau {{ .Labels.tau }} is off the room's baseline (|t| or |EWMA t| = {{ printf "%.1f" .Value }})
            {{- end }}{{ end }}
