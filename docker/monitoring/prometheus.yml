# Prometheus for docker/compose.monitoring.yml: scrapes the evaluator's
# /metrics (Prometheus text format; docs/deployment.md lists the series)
# every 5 s. `evaluator` is the service name in compose.demo.yml,
# compose.train.yml and compose.planner.yml, on the project's network.
global:
  scrape_interval: 5s
  scrape_timeout: 4s
  evaluation_interval: 15s

scrape_configs:
  - job_name: navsafe-eval
    metrics_path: /metrics
    static_configs:
      - targets: ["evaluator:8080"]
