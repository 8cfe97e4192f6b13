"""What several tasks share without importing each other (tasks never import each other): drawing helpers."""
