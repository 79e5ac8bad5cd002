// npm draco3d's encoder and decoder modules in node, and a helper that encodes a small patch the
// way the engine does: named attributes (metadata entry "name") for both ends and both controls.
import draco3d from 'draco3d';

let encoderPromise = null, decoderPromise = null;

export function encoderModule() {

	if ( ! encoderPromise ) encoderPromise = draco3d.createEncoderModule( {} );
	return encoderPromise;

}

export function decoderModule() {

	if ( ! decoderPromise ) decoderPromise = draco3d.createDecoderModule( {} );
	return decoderPromise;

}

/**
 * Encodes faces (Uint32Array) and { name: { array, itemSize } } attributes; returns Uint8Array.
 * `metadata` ({ name: int | string }) becomes the geometry metadata (polymorph_format, keyframes, ...).
 */
export async function encodeMesh( faces, attributes, { quantizationBits = 0, sequential = true, metadata = null } = {} ) {

	const draco = await encoderModule();
	const encoder = new draco.Encoder();
	const builder = new draco.MeshBuilder();
	const mesh = new draco.Mesh();
	const metaBuilder = new draco.MetadataBuilder();
	const numFaces = faces.length / 3;
	builder.AddFacesToMesh( mesh, numFaces, faces );
	let numPoints = 0;
	// The geometry metadata first: attribute metadata lives inside it, once made AddMetadata fails.
	if ( metadata ) {

		const meta = new draco.Metadata();
		for ( const [ name, value ] of Object.entries( metadata ) ) {

			if ( typeof value === 'string' ) metaBuilder.AddStringEntry( meta, name, value );
			else metaBuilder.AddIntEntry( meta, name, value );

		}

		if ( ! builder.AddMetadata( mesh, meta ) ) throw new Error( 'test encoder: AddMetadata failed' );

	}

	for ( const [ name, a ] of Object.entries( attributes ) ) {

		numPoints = a.array.length / a.itemSize;
		const type = name === 'position_a' ? draco.POSITION : /^normal_/.test( name ) ? draco.NORMAL : draco.GENERIC;
		const id = a.array instanceof Uint32Array ? builder.AddUInt32Attribute( mesh, type, numPoints, a.itemSize, a.array ) : builder.AddFloatAttributeToMesh( mesh, type, numPoints, a.itemSize, a.array );
		const meta = new draco.Metadata();
		metaBuilder.AddStringEntry( meta, 'name', name );
		builder.SetMetadataForAttribute( mesh, id, meta );

	}

	if ( quantizationBits ) {

		encoder.SetAttributeQuantization( draco.POSITION, quantizationBits );
		encoder.SetAttributeQuantization( draco.GENERIC, quantizationBits );

	}

	if ( sequential ) encoder.SetEncodingMethod( draco.MESH_SEQUENTIAL_ENCODING );
	const out = new draco.DracoInt8Array();
	const length = encoder.EncodeMeshToDracoBuffer( mesh, out );
	if ( ! length ) throw new Error( 'test encoder: encoding failed' );
	const bytes = new Uint8Array( length );
	for ( let i = 0; i < length; i ++ ) bytes[ i ] = out.GetValue( i );
	draco.destroy( out );
	draco.destroy( mesh );
	draco.destroy( builder );
	draco.destroy( encoder );
	draco.destroy( metaBuilder );
	return bytes;

}
