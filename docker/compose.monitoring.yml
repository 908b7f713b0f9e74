# Monitoring overlay: Prometheus scraping the evaluator's /metrics and Grafana
# with the provisioned `navsafe evaluation` dashboard (success / collision /
# timeout rates, episodes by outcome, time in the safety zone and minimum
# distance per class, steps/s per server, rejected samples). Official images,
# pinned by tag. Add it to any of the other compose files (they all name
# their evaluator `evaluator`):
#
#   docker-compose -f docker/compose.train.yml -f docker/compose.monitoring.yml up --build
#   docker-compose -f docker/compose.demo.yml -f docker/compose.monitoring.yml up --build
#
# Grafana: http://127.0.0.1:3000/ (anonymous viewers; admin/admin to edit),
# Prometheus: http://127.0.0.1:9090/. Ports: NAVSAFE_GRAFANA_PORT,
# NAVSAFE_PROMETHEUS_PORT; bind address NAVSAFE_MONITORING_BIND.
# Relative paths are relative to this directory (docker/).
version: "2.4"

services:
  prometheus:
    image: prom/prometheus:v2.42.0
    command:
      - --config.file=/etc/prometheus/prometheus.yml
      - --storage.tsdb.path=/prometheus
      - --storage.tsdb.retention.time=15d
    volumes:
      - ./monitoring/prometheus.yml:/etc/prometheus/prometheus.yml:ro
      - prometheus:/prometheus
    ports:
      - "${NAVSAFE_MONITORING_BIND:-127.0.0.1}:${NAVSAFE_PROMETHEUS_PORT:-9090}:9090"

  grafana:
    image: grafana/grafana:9.5.3
    depends_on: [prometheus]
    environment:
      GF_AUTH_ANONYMOUS_ENABLED: "true"
      GF_AUTH_ANONYMOUS_ORG_ROLE: Viewer
      GF_USERS_ALLOW_SIGN_UP: "false"
      GF_ANALYTICS_REPORTING_ENABLED: "false"
      GF_ANALYTICS_CHECK_FOR_UPDATES: "false"
      GF_DASHBOARDS_DEFAULT_HOME_DASHBOARD_PATH: /etc/grafana/dashboards/navsafe.json
    volumes:
      - ./monitoring/grafana/provisioning:/etc/grafana/provisioning:ro
      - ./monitoring/grafana/dashboards:/etc/grafana/dashboards:ro
      - grafana:/var/lib/grafana
    ports:
      - "${NAVSAFE_MONITORING_BIND:-127.0.0.1}:${NAVSAFE_GRAFANA_PORT:-3000}:3000"

volumes:
  prometheus:
  grafana:
