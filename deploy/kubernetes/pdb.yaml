# A voluntary disruption (a node drain) leaves at least one replica answering.
apiVersion: policy/v1
kind: PodDisruptionBudget
metadata:
  name: gustlimit
spec:
  minAvailable: 1
  selector:
    matchLabels:
      app.kubernetes.io/name: gustlimit
