# Grafana dashboard provider: loads every JSON dashboard of the directory
# docker/compose.monitoring.yml mounts at /etc/grafana/dashboards.
apiVersion: 1

providers:
  - name: navsafe
    folder: navsafe
    type: file
    disableDeletion: true
    allowUiUpdates: false
    updateIntervalSeconds: 30
    options:
      path: /etc/grafana/dashboards
      foldersFromFilesStructure: false
