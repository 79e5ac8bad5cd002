// Draco decoding proper, independent of threads: the worker (draco.worker.js) calls it with the
// decoder module from npm `draco3d`, and the unit tests call it with the same module in node.
//
// decodeDraco( draco, bytes, request ) -> { index, attributes: [{ name, array, itemSize, normalized }],
//                                            vertexCount, faceCount, geometryType, metadata? }
// request.attributeIDs   : { name: draco unique id }  (glTF KHR_draco_mesh_compression, stream headers)
// request.attributeTypes : { name: 'Float32Array' | 'Uint16Array' | ... } (default Float32Array)
// request.byMetadata     : also decode every attribute that carries a metadata entry "name"
// request.includeAll     : also decode every remaining attribute, named by its type and unique id
// request.geometryMetadata : also read the geometry metadata entries the stream payloads carry
//                          (proto/stream-frames.md) into result.metadata: { generator, polymorph_format,
//                          keyframes, patch, patch_count }, each only when present

const TYPED = {
	Float32Array: { ctor: Float32Array, dt: 'DT_FLOAT32' },
	Int8Array: { ctor: Int8Array, dt: 'DT_INT8' },
	Int16Array: { ctor: Int16Array, dt: 'DT_INT16' },
	Int32Array: { ctor: Int32Array, dt: 'DT_INT32' },
	Uint8Array: { ctor: Uint8Array, dt: 'DT_UINT8' },
	Uint16Array: { ctor: Uint16Array, dt: 'DT_UINT16' },
	Uint32Array: { ctor: Uint32Array, dt: 'DT_UINT32' },
};

const TYPE_NAMES = [ 'POSITION', 'NORMAL', 'COLOR', 'TEX_COORD', 'GENERIC' ];

export function decodeDraco( draco, bytes, request = {} ) {

	const u8 = bytes instanceof Uint8Array ? bytes : new Uint8Array( bytes );
	const decoder = new draco.Decoder();
	const buffer = new draco.DecoderBuffer();
	buffer.Init( u8, u8.byteLength );
	let geometry = null;
	try {

		const type = decoder.GetEncodedGeometryType( buffer );
		let status;
		if ( type === draco.TRIANGULAR_MESH ) {

			geometry = new draco.Mesh();
			status = decoder.DecodeBufferToMesh( buffer, geometry );

		} else if ( type === draco.POINT_CLOUD ) {

			geometry = new draco.PointCloud();
			status = decoder.DecodeBufferToPointCloud( buffer, geometry );

		} else {

			throw new Error( 'dracoDecode: not a Draco mesh or point cloud (' + u8.byteLength + ' bytes)' );

		}

		if ( ! status.ok() || geometry.ptr === 0 ) throw new Error( 'dracoDecode: decoding failed: ' + status.error_msg() );
		return _extract( draco, decoder, geometry, type === draco.TRIANGULAR_MESH, request );

	} finally {

		if ( geometry ) draco.destroy( geometry );
		draco.destroy( buffer );
		draco.destroy( decoder );

	}

}

function _extract( draco, decoder, geometry, isMesh, request ) {

	const vertexCount = geometry.num_points();
	const out = { vertexCount, faceCount: isMesh ? geometry.num_faces() : 0, geometryType: isMesh ? 'mesh' : 'points', attributes: [], index: null };
	if ( isMesh ) {

		const numIndices = out.faceCount * 3;
		const byteLength = numIndices * 4;
		const ptr = draco._malloc( byteLength );
		decoder.GetTrianglesUInt32Array( geometry, byteLength, ptr );
		out.index = new Uint32Array( draco.HEAPF32.buffer, ptr, numIndices ).slice();
		draco._free( ptr );

	}

	if ( request.geometryMetadata ) out.metadata = _geometryMetadata( draco, decoder, geometry );
	const wanted = new Map(); // unique id -> name
	const types = request.attributeTypes || {};
	for ( const name in request.attributeIDs || {} ) wanted.set( request.attributeIDs[ name ], name );
	const numAttributes = geometry.num_attributes();
	if ( request.byMetadata || request.includeAll ) {

		const querier = new draco.MetadataQuerier();
		for ( let i = 0; i < numAttributes; i ++ ) {

			const attribute = decoder.GetAttribute( geometry, i );
			const uid = attribute.unique_id();
			if ( wanted.has( uid ) ) continue;
			let name = null;
			const meta = decoder.GetAttributeMetadata( geometry, i );
			if ( meta.ptr !== 0 && querier.HasEntry( meta, 'name' ) ) name = querier.GetStringEntry( meta, 'name' );
			if ( ! name && request.includeAll ) name = ( TYPE_NAMES[ attribute.attribute_type() ] || 'ATTR' ) + '_' + uid;
			if ( name ) wanted.set( uid, name );

		}

		draco.destroy( querier );

	}

	for ( const [ uid, name ] of wanted ) {

		const attribute = decoder.GetAttributeByUniqueId( geometry, uid );
		if ( ! attribute || attribute.ptr === 0 ) throw new Error( 'dracoDecode: no attribute with unique id ' + uid + ' (' + name + ')' );
		const typeName = types[ name ] || 'Float32Array';
		const typed = TYPED[ typeName ];
		if ( ! typed ) throw new Error( 'dracoDecode: unsupported array type ' + typeName + ' for ' + name );
		const itemSize = attribute.num_components();
		const count = vertexCount * itemSize;
		const byteLength = count * typed.ctor.BYTES_PER_ELEMENT;
		const ptr = draco._malloc( byteLength );
		decoder.GetAttributeDataArrayForAllPoints( geometry, attribute, draco[ typed.dt ], byteLength, ptr );
		const array = new typed.ctor( draco.HEAPF32.buffer, ptr, count ).slice();
		draco._free( ptr );
		out.attributes.push( { name, array, itemSize, normalized: attribute.normalized() } );

	}

	return out;

}

// Draco metadata entries have no type tag: the names the payloads use, with their types.
const METADATA_INTS = [ 'polymorph_format', 'keyframes', 'patch', 'patch_count' ];
const METADATA_STRINGS = [ 'generator' ];

function _geometryMetadata( draco, decoder, geometry ) {

	const out = {};
	const meta = decoder.GetMetadata( geometry );
	if ( ! meta || meta.ptr === 0 ) return out;
	const querier = new draco.MetadataQuerier();
	try {

		for ( const name of METADATA_INTS ) if ( querier.HasEntry( meta, name ) ) out[ name ] = querier.GetIntEntry( meta, name );
		for ( const name of METADATA_STRINGS ) if ( querier.HasEntry( meta, name ) ) out[ name ] = querier.GetStringEntry( meta, name );

	} finally {

		draco.destroy( querier );

	}

	return out;

}

/** The ArrayBuffers of a decode result, for postMessage transfer lists. */
export function transferables( result ) {

	const list = result.attributes.map( ( a ) => a.array.buffer );
	if ( result.index ) list.push( result.index.buffer );
	return list;

}
