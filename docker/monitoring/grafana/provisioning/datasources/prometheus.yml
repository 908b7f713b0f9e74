# Grafana data source: the Prometheus of docker/compose.monitoring.yml. The
# dashboard (../../dashboards/navsafe.json) refers to it by this uid.
apiVersion: 1

datasources:
  - name: Prometheus
    uid: navsafe-prometheus
    type: prometheus
    access: proxy
    url: http://prometheus:9090
    isDefault: true
    editable: false
    jsonData:
      timeInterval: 5s
