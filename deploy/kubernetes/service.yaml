apiVersion: v1
kind: Service
metadata:
  name: gustlimit
  labels:
    app.kubernetes.io/name: gustlimit
spec:
  selector:
    app.kubernetes.io/name: gustlimit
  ports:
    - name: http
      port: 80
      targetPort: http
      protocol: TCP
