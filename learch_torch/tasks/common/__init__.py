"""What several tasks share without importing each other (tasks never import each other): drawing helpers and
reading JSON files with one-line errors."""
