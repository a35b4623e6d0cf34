# The namespace every scanrig object lives in (the worker's front-end target and the KEDA
# scaler name services by their full name in it).
apiVersion: v1
kind: Namespace
metadata:
  name: scanrig
