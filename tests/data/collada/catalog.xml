<?xml version="1.0"?>
<!DOCTYPE catalog PUBLIC "-//OASIS//DTD XML Catalogs V1.1//EN" "http://www.oasis-open.org/committees/entity/release/1.1/catalog.dtd">
<!-- Lets xmllint validate against the COLLADA 1.4.1 schema without a network: the schema
     imports the XML namespace schema from http://www.w3.org/2001/03/xml.xsd, mapped here to the
     W3C xml.xsd beside this file (copied from Debian's xmltooling-schemas package,
     /usr/share/xml/xmltooling/xml.xsd; W3C licence, see xml.xsd.SOURCE). -->
<catalog xmlns="urn:oasis:names:tc:entity:xmlns:xml:catalog">
  <system systemId="http://www.w3.org/2001/03/xml.xsd" uri="xml.xsd"/>
  <uri name="http://www.w3.org/2001/03/xml.xsd" uri="xml.xsd"/>
</catalog>
