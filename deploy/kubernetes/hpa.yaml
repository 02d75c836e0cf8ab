# More replicas when the solver keeps the CPUs busy; every call can go to any replica.
apiVersion: autoscaling/v2
kind: HorizontalPodAutoscaler
metadata:
  name: gustlimit
spec:
  scaleTargetRef:
    apiVersion: apps/v1
    kind: Deployment
    name: gustlimit
  minReplicas: 2
  maxReplicas: 10
  metrics:
    - type: Resource
      resource:
        name: cpu
        target:
          type: Utilization
          averageUtilization: 70
